"""ROS side of the parameter schema: descriptors from ParamSpec rows, live changes, start-up.

A parameter starts at the value the command line or the user's params files give it, else
at the package's (``config/*.yaml``, read here rather than by rcl, which keeps the file's value
over an override of another type), checked by its ParamSpec. It is then read-only (its
descriptor says so, and rclpy refuses a set) or live: a set is checked with the same
ParamSpec and then applied by the node, or refused with the reason and nothing changes. So
every value the node reports is one it runs with and one that ``--params-file`` accepts. An
integer is taken wherever a float is declared.
"""

from __future__ import annotations

import array
import difflib
import gc
import math
import os
import re
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import LoggingSeverity, get_logger_level, set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from scara_ros.core.params import (
    ConfigError,
    ParamSpec,
    ParamValue,
    StringList,
    config_values,
    flatten,
)
from scara_ros.dds import PROFILE, use_scara_profile
from scara_ros.processes import exit_flushed
from scara_ros.ros.node_help import ENTRY_POINTS, asks_for_help, entry_point_of, help_for_file
from scara_ros.ros.schema import PER_ARM_PREFIX
from scara_ros.ros.stop import (
    STOP,
    STOP_TIMEOUT_SEC,
    bounded_teardown,
    destroy,
    spin,
    stop_on_signals,
)

RCLError = rclpy_implementation.RCLError
UnknownROSArgsError = rclpy_implementation.UnknownROSArgsError
MAX_DOMAIN_ID = 232  # Fast DDS's ports (7400 + 250 per domain) end at 65535 beyond it
RCLPY_PARAMS = ("use_sim_time", "start_type_description_service")  # every rclpy node's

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
    """Declare ``specs`` on ``node`` and return their values, each checked by its spec.

    A value comes from the command line or the user's params files, else from the package's
    ``config/*.yaml``; an integer is taken where a float is declared; ConfigError if a value
    is of another type or out of its bounds.
    """
    overrides = _overrides(node)
    defaults = config_values()
    values = {}
    for spec in specs:
        given = overrides.get(spec.name)
        value = _plain(given.value) if given is not None else defaults.get(spec.name, (None,))[0]
        if value is not None:
            value = spec.check(value)
            overrides[spec.name] = Parameter(spec.name, _ROS_TYPES[spec.kind], value)
            values[spec.name] = value
        node.declare_parameter(spec.name, _ROS_TYPES[spec.kind], descriptor(spec))
    return values


def undeclared(node: Node, prefix: str) -> list[str]:
    """Names under ``prefix`` given to ``node`` (command line, params files) that it has not
    declared."""
    return [n for n in _overrides(node) if n.startswith(prefix) and not node.has_parameter(n)]


def _overrides(node: Node) -> dict[str, Parameter]:
    """The values ``node`` was started with (command line, params files), by name: rclpy
    7.1 keeps them in ``Node._parameter_overrides``, with no public accessor."""
    return node._parameter_overrides


def _plain(value: object) -> object:
    """A parameter value with its arrays as lists."""
    return list(value) if isinstance(value, tuple | array.array) else value


def _as_declared(parameter: Parameter, spec: ParamSpec | None) -> Parameter:
    """``parameter`` as a float (array) if ``spec`` is one and it is an integer (array)."""
    if spec is not None and spec.kind is float and parameter.type_ is Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if spec is not None and spec.kind is list and parameter.type_ is Parameter.Type.INTEGER_ARRAY:
        values = [float(v) for v in parameter.value]
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY, values)
    return parameter


Apply = Callable[[dict[str, ParamValue]], None]


def apply_live(
    node: Node, specs: Iterable[ParamSpec], values: dict[str, ParamValue], apply: Apply
) -> None:
    """Apply sets of the live ``specs`` on ``node`` through ``apply``, or refuse them.

    ``values`` are the node's current values (from :func:`declare`), kept up to date. An
    integer set where a float is declared is taken as that float, as at start.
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

    node.add_pre_set_parameters_callback(
        lambda parameters: [_as_declared(p, live.get(p.name)) for p in parameters]
    )
    node.add_on_set_parameters_callback(on_set)


class StartError(Exception):
    """Why a node cannot start, in one line that names the value and what changes it."""


def check_arguments(argv: Sequence[str], entry_point: str | None) -> None:
    """Refuse, with StartError, what rcl would refuse unclearly or take silently: arguments
    before ``--ros-args``, a params file that is missing or not one, a namespace or node
    name rcl refuses, a ROS_DOMAIN_ID out of range; and, with ConfigError, parameters
    ``entry_point`` (if known) does not have."""
    own, ros = split_arguments(argv)
    if own:
        raise StartError(f"unexpected argument {own[0]!r}: ROS arguments follow --ros-args")
    files = {}
    for flag, value in ros:
        if flag == "--params-file":
            files[value] = read_params_file(value)
        elif flag in ("-r", "--remap"):
            check_remap(value)
    check_domain_id(os.environ.get("ROS_DOMAIN_ID", ""))
    if entry_point is not None:
        check_parameter_names(entry_point, command_line_parameters(ros))
        for path, document in files.items():
            check_params_file_names(path, document)


_ROS_FLAGS_WITH_VALUE = frozenset(
    (
        "-p",
        "--param",
        "-r",
        "--remap",
        "--params-file",
        "-e",
        "--enclave",
        "--log-level",
        "--log-config-file",
    )
)


def split_arguments(argv: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """The arguments outside ``--ros-args ... [--]`` (after the program), and (flag, value)
    of each ROS argument that takes a value."""
    own, ros_pairs, ros, flag = [], [], False, None
    for argument in argv[1:]:
        if flag is not None:
            ros_pairs.append((flag, argument))
            flag = None
        elif argument == "--ros-args" or (ros and argument == "--"):
            ros = argument == "--ros-args"
        elif not ros:
            own.append(argument)
        elif argument in _ROS_FLAGS_WITH_VALUE:
            flag = argument
    return own, ros_pairs


def command_line_parameters(ros_pairs: Iterable[tuple[str, str]]) -> set[str]:
    """Names set with ``-p NAME:=VALUE`` for every node (no ``node:`` prefix)."""
    names = (value.partition(":=")[0] for flag, value in ros_pairs if flag in ("-p", "--param"))
    return {name for name in names if ":" not in name}


def check_parameter_names(entry_point: str, by_hand: Iterable[str]) -> None:
    """ConfigError naming a parameter set with ``-p`` that ``entry_point``'s node lacks."""
    specs = ENTRY_POINTS[entry_point][1]
    own = {spec.name for spec in specs} | set(RCLPY_PARAMS)
    per_arm = any(spec.name == "arms" for spec in specs)  # a fleet: initial_positions_of.*
    for name in by_hand:
        if name not in own and not (per_arm and name.startswith(PER_ARM_PREFIX)):
            raise ConfigError(f"{name} is not a parameter of {entry_point}{_nearest(name, own)}")


def check_params_file_names(path: str, document: dict | None) -> None:
    """ConfigError naming a parameter of params file ``path`` (in ``/**`` or a scara node's
    section) that no scara_ros node has: a file may serve several nodes, each taking its
    own."""
    known = set(config_values()) | set(RCLPY_PARAMS)
    known |= {spec.name for _, specs in ENTRY_POINTS.values() for spec in specs}
    for section, values in (document or {}).items():
        if section == "/**" or section.rpartition("/")[2] in ENTRY_POINTS:
            for name in flatten(values["ros__parameters"]):
                if name not in known and not name.startswith(PER_ARM_PREFIX):
                    raise ConfigError(
                        f"{name} in {path} is not a parameter of any scara_ros node"
                        + _nearest(name, known)
                    )


def _nearest(name: str, names: Iterable[str]) -> str:
    nearest = difflib.get_close_matches(name, sorted(names), n=1)
    return f" (did you mean {nearest[0]}?)" if nearest else ""


def read_params_file(path: str) -> dict | None:
    """The document of params file ``path``; StartError unless it is a readable YAML file
    of ``NODE: {ros__parameters: {...}}`` sections (or empty)."""
    try:
        document = yaml.safe_load(Path(path).read_text())
    except OSError as error:
        raise StartError(f"params file {path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        where = getattr(error, "problem_mark", None)
        line = f" (line {where.line + 1})" if where else ""
        raise StartError(f"params file {path} is not YAML{line}") from None
    sections = document.values() if isinstance(document, dict) else [document]
    if document is not None and not all(
        isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict)
        for section in sections
    ):
        raise StartError(
            f"params file {path} is not a ROS 2 params file (NODE: ros__parameters: NAME: VALUE)"
        )
    return document


def check_remap(rule: str) -> None:
    """StartError if ``rule`` sets a namespace (``__ns``) or node name (``__node``) rcl refuses."""
    target, _, value = rule.partition(":=")
    target = target.rpartition(":")[2]  # a node:__ns:=... rule
    if target == "__ns":
        if not value.startswith("/"):
            raise StartError(f"namespace {value!r} is not absolute: pass -r __ns:=/{value}")
        problem = rclpy_implementation.rclpy_get_validation_error_for_namespace(value)
        if problem:
            raise StartError(f"namespace {value!r}: {problem[0]}: pass -r __ns:=/NAME")
    elif target in ("__node", "__name"):
        problem = rclpy_implementation.rclpy_get_validation_error_for_node_name(value)
        if problem:
            raise StartError(f"node name {value!r}: {problem[0]}: pass -r __node:=NAME")


def check_domain_id(text: str) -> None:
    """StartError unless ``text`` (ROS_DOMAIN_ID) is empty or a domain Fast DDS can use."""
    if text.strip() and not (text.strip().isdigit() and int(text) <= MAX_DOMAIN_ID):
        raise StartError(f"ROS_DOMAIN_ID={text} is not 0..{MAX_DOMAIN_ID}: set ROS_DOMAIN_ID=N")


def init(argv: Sequence[str]) -> None:
    """``rclpy.init`` with rcl's own error logs held back: its error is raised as StartError."""
    before = get_logger_level("rcl")
    set_logger_level("rcl", LoggingSeverity.FATAL)
    try:  # with no handlers of rclpy's: they race its executors (see stop_on_signals)
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except UnknownROSArgsError as error:
        unknown = " ".join(re.findall(r"'([^']*)'", str(error)))  # str of a list of them
        raise StartError(f"unknown ROS argument {unknown} (-h goes before --ros-args)") from None
    except RCLError as error:
        raise StartError(rcl_reason(error)) from None
    finally:
        if get_logger_level("rcl") == LoggingSeverity.FATAL:  # not set by --log-level
            set_logger_level("rcl", before)


def rcl_reason(error: Exception) -> str:
    """rcl's error message in one line, without its source locations."""
    return " ".join(re.sub(r",? at /[^,]*:\d+", "", str(error)).split())


def run(
    make_node: Callable[[], Node],
    args: Sequence[str] | None = None,
    executor: Callable[[], Executor] = SingleThreadedExecutor,
    serve: Callable[[Node], None] | None = None,
    dds_profile: str = PROFILE,
) -> None:
    """Start a node (its parameters: :func:`declare`) with the package's Fast DDS profile
    ``dds_profile`` (see :func:`use_scara_profile`), spin it (or hand it to ``serve``,
    which returns when the process is to stop), and stop it cleanly.

    ``-h`` or ``--help`` before ``--ros-args`` prints the help and starts nothing. A node that
    cannot start (invalid configuration, arguments rcl refuses) ends the process with one
    line naming the value and what changes it, and exit status 1.
    """
    argv = list(sys.argv if args is None else args)
    program = Path(argv[0]).name
    source = sys.modules[make_node.__module__].__file__
    if asks_for_help(argv):
        print(help_for_file(source, program))
        return
    stop_on_signals()  # a signal during start stops the node as soon as it is made
    try:
        check_arguments(argv, entry_point_of(source))
        use_scara_profile(dds_profile)
        init(argv)
        node = make_node()
        gc.freeze()  # what start made lives on: spare each full collection from walking it
    except (ConfigError, InvalidParameterValueException) as error:
        rclpy.try_shutdown()
        raise SystemExit(f"{program}: invalid configuration: {error}") from None
    except (StartError, RCLError) as error:  # RCLError: e.g. DDS security asked for, impossible
        rclpy.try_shutdown()
        raise SystemExit(f"{program}: cannot start: {rcl_reason(error)}") from None
    try:
        serve(node) if serve else spin_node(node, executor())
    finally:
        if STOP.reason:
            node.get_logger().info(f"stopped by {STOP.reason}")
        with bounded_teardown(program):
            # a wait-set generator an executor left in a reference cycle keeps the node's
            # handle in use, and rclpy's destroy_node then spins for ever holding the GIL
            # (seen once: scara_ik_service at 80 % CPU in destroy_when_not_in_use for 53 min
            # after 'stopped by SIGINT'); collect such cycles first (gc.freeze spares the rest)
            gc.collect()
            destroy(node)
            rclpy.try_shutdown()
    exit_flushed(0)


def spin_node(node: Node, executor: Executor) -> None:
    """Spin ``node`` on ``executor`` until STOP, then wait for its callbacks to end."""
    executor.add_node(node)
    try:
        spin(executor)
    finally:
        executor.shutdown(timeout_sec=STOP_TIMEOUT_SEC)
