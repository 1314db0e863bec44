"""ROS side of the parameter schema: descriptors from ParamSpec rows, live changes, start-up.

A parameter is read-only (its descriptor says so, and rclpy refuses a set) or live: a set is
checked with the same ParamSpec as at start and then applied by the node, or refused with
the reason and nothing changes. So every value the node reports is one it runs with and
one that ``--params-file`` accepts.
"""

from __future__ import annotations

import gc
import math
import sys
from collections.abc import Callable, Iterable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import (
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from scara_ros.core.params import ConfigError, ParamSpec, ParamValue, StringList, config_path
from scara_ros.dds import PROFILE, use_scara_profile
from scara_ros.nodes.stop import STOP, STOP_TIMEOUT_SEC, spin, stop_on_signals
from scara_ros.processes import exit_flushed

RCLError = rclpy_implementation.RCLError

DEFAULT_PARAMS_FILES = ("arm.yaml",)

_ROS_TYPES = {
    float: Parameter.Type.DOUBLE,
    int: Parameter.Type.INTEGER,
    str: Parameter.Type.STRING,
    bool: Parameter.Type.BOOL,
    list: Parameter.Type.DOUBLE_ARRAY,
    StringList: Parameter.Type.STRING_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """A ROS parameter descriptor that lets rclpy itself refuse out-of-range values."""
    text = spec.description
    if spec.choices:
        text += f" (one of: {', '.join(spec.choices)})"
    result = ParameterDescriptor(name=spec.name, description=text, read_only=spec.read_only)
    if spec.kind is float and (spec.minimum is not None or spec.maximum is not None):
        low = -math.inf if spec.minimum is None else spec.minimum
        high = math.inf if spec.maximum is None else spec.maximum
        result.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    return result


def declare(node: Node, specs: Iterable[ParamSpec]) -> dict[str, ParamValue]:
    """Declare ``specs`` on ``node`` (values from the params files) and return the values."""
    values = {}
    for spec in specs:
        parameter = node.declare_parameter(spec.name, _ROS_TYPES[spec.kind], descriptor(spec))
        try:
            value = parameter.value
        except ParameterUninitializedException:
            continue
        if value is None:  # declared, not set
            continue
        values[spec.name] = list(value) if spec.kind in (list, StringList) else value
    return values


Apply = Callable[[dict[str, ParamValue]], None]


def apply_live(
    node: Node, specs: Iterable[ParamSpec], values: dict[str, ParamValue], apply: Apply
) -> None:
    """Apply sets of the live ``specs`` on ``node`` through ``apply``, or refuse them.

    ``values`` are the node's current values (from :func:`declare`), kept up to date.
    ``apply(new_values)`` gets every value as it would be after the set; it raises
    ConfigError (the set is refused with its message) or applies them.
    """
    live = {spec.name: spec for spec in specs if not spec.read_only}

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        changed = {}
        try:
            for parameter in parameters:
                spec = live.get(parameter.name)
                if spec is not None:
                    value = parameter.value
                    changed[spec.name] = spec.check(list(value) if spec.kind is list else value)
            if changed:
                apply(values | changed)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        values.update(changed)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def with_default_params(argv: Sequence[str], files: Iterable[str]) -> list[str]:
    """Put the package's parameter files before the user's arguments, which override them."""
    defaults = []
    for name in files:
        defaults += ["--params-file", str(config_path(name))]
    return [argv[0], "--ros-args", *defaults, "--", *argv[1:]]


def run(
    make_node: Callable[[], Node],
    args: Sequence[str] | None = None,
    params_files: Iterable[str] = DEFAULT_PARAMS_FILES,
    executor: Callable[[], Executor] = SingleThreadedExecutor,
    serve: Callable[[Node], None] | None = None,
    dds_profile: str = PROFILE,
) -> None:
    """Start a node with the default parameter files and the package's Fast DDS profile
    ``dds_profile`` (see :func:`use_scara_profile`), spin it (or hand it to ``serve``,
    which returns when the process is to stop), and stop it cleanly.

    Invalid configuration ends the process with a message naming the parameter and the bound
    and a non-zero exit status.
    """
    argv = list(sys.argv if args is None else args)
    stop_on_signals()  # a signal during start stops the node as soon as it is made
    try:
        use_scara_profile(dds_profile)
        rclpy.init(  # with no handlers of rclpy's: they race its executors (see stop_on_signals)
            args=with_default_params(argv, params_files),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        node = make_node()
        gc.freeze()  # what start made lives on: spare each full collection from walking it
    except (ConfigError, InvalidParameterValueException) as error:
        rclpy.try_shutdown()
        raise SystemExit(f"{argv[0]}: invalid configuration: {error}") from None
    except RCLError as error:  # e.g. DDS security asked for and impossible
        rclpy.try_shutdown()
        raise SystemExit(f"{argv[0]}: cannot start: {error}") from None
    try:
        serve(node) if serve else spin_node(node, executor())
    finally:
        if STOP.reason:
            node.get_logger().info(f"stopped by {STOP.reason}")
        node.destroy_node()
        rclpy.try_shutdown()
    exit_flushed(0)


def spin_node(node: Node, executor: Executor) -> None:
    """Spin ``node`` on ``executor`` until STOP, then wait for its callbacks to end."""
    executor.add_node(node)
    try:
        spin(executor)
    finally:
        executor.shutdown(timeout_sec=STOP_TIMEOUT_SEC)
