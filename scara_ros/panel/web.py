"""The panel's web side: the page, and a websocket that streams the arm and takes commands.

The server checks everything the page sends (numbers finite, joints within limits, known
modes, elbows and methods) with the core's own checks, so the page gets the same refusals
as the services' clients. The arm is drawn from :func:`~scara_ros.core.arm.kinematics.link_points`
(the core's FK), sent with every state at 30 Hz.
"""

from __future__ import annotations

import asyncio
import json
import math
from importlib.resources import files
from typing import Any

from aiohttp import WSCloseCode, WSMsgType, web
from geometry_msgs.msg import Point

from scara_interfaces.action import MoveJoints, MoveLinear, MoveToPose
from scara_interfaces.srv import SolveFK, SolveIK
from scara_ros.core.arm.kinematics import ELBOWS, IK_METHODS, forward, link_points
from scara_ros.core.arm.model import JOINT_NAMES, JOINT_UNITS, ScaraModel, joint_vector_error
from scara_ros.core.motion.limits import load_motion_limits
from scara_ros.core.motion.linear_move import linear_goal, plan_linear
from scara_ros.core.motion.planner import MODES
from scara_ros.core.outcome import RefusedError, Verdict  # page input refused, and why
from scara_ros.core.sample import JointSample
from scara_ros.panel.bridge import ArmBridge

STATE_PERIOD_SEC = 1.0 / 30.0  # the page redraws with every state
LINEAR = "linear"  # the goal mode the page shows for a straight line
LIMITS = load_motion_limits()  # the default configuration's, to say why a line is refused
STATIC = files("scara_ros.panel") / "static"
FILES = {  # URL path: (file under static/, content type)
    "/": ("index.html", "text/html"),
    "/panel.js": ("panel.js", "application/javascript"),
    "/vendor/uPlot.iife.min.js": ("vendor/uPlot.iife.min.js", "application/javascript"),
    "/vendor/uPlot.min.css": ("vendor/uPlot.min.css", "text/css"),
}


def make_app(bridge: ArmBridge, model: ScaraModel) -> web.Application:
    app = web.Application()
    app["bridge"], app["model"], app["sockets"] = bridge, model, set()
    app.on_shutdown.append(close_sockets)
    for path in FILES:
        app.router.add_get(path, static_file)
    app.router.add_get("/ws", stream)
    return app


async def close_sockets(app: web.Application) -> None:
    """Close the pages' websockets, so that stopping never waits for a browser."""
    for socket in list(app["sockets"]):
        await socket.close(code=WSCloseCode.GOING_AWAY, message=b"the panel is stopping")


async def static_file(request: web.Request) -> web.Response:
    """The page, its script and the vendored plotting library (shipped in the package)."""
    name, content_type = FILES[request.path]
    return web.Response(text=(STATIC / name).read_text(), content_type=content_type)


async def stream(request: web.Request) -> web.WebSocketResponse:
    """Send the model once, then states at 30 Hz; answer each command as it comes."""
    socket = web.WebSocketResponse()
    await socket.prepare(request)
    bridge, model = request.app["bridge"], request.app["model"]
    request.app["sockets"].add(socket)
    await socket.send_json({"type": "model", **model_data(model)})
    sender = asyncio.create_task(send_states(socket, bridge, model))
    try:
        async for message in socket:
            if message.type != WSMsgType.TEXT:
                continue
            reply = await answer(bridge, model, message.data)
            await socket.send_json(reply)
    finally:
        sender.cancel()
        request.app["sockets"].discard(socket)
    return socket


async def send_states(socket: web.WebSocketResponse, bridge: ArmBridge, model: ScaraModel):
    while not socket.closed:
        await socket.send_json(state_data(bridge, model))
        await asyncio.sleep(STATE_PERIOD_SEC)


def model_data(model: ScaraModel) -> dict[str, Any]:
    return {
        "joints": list(JOINT_NAMES),
        "units": list(JOINT_UNITS),
        "lower": model.lower.tolist(),
        "upper": model.upper.tolist(),
        "reach": [model.reach_min, model.reach_max],
        "singular_below": model.manipulability_threshold,
        "d1": model.d1,
        "modes": list(MODES),
        "methods": list(IK_METHODS),
    }


def state_data(bridge: ArmBridge, model: ScaraModel) -> dict[str, Any]:
    """What the page draws: joints, the arm's points and tool pose, status, goal."""
    data: dict[str, Any] = {"type": "state", "missing": bridge.missing()}
    if bridge.q is not None:
        position, yaw = forward(model, bridge.q)
        data |= {
            "stamp": bridge.stamp,
            "q": bridge.q.tolist(),
            "qd": bridge.qd.tolist(),
            "points": link_points(model, bridge.q).tolist(),
            "tool": position.tolist(),
            "yaw": float(yaw),
        }
    if bridge.status is not None:
        values = {item.key: item.value for item in bridge.status.values}
        level = bridge.status.level
        data["status"] = {
            "level": ord(level) if isinstance(level, bytes) else int(level),
            "message": bridge.status.message,
            "real_time_factor": values.get("real_time_factor", ""),
        }
    if bridge.jacobian is not None:
        data["manipulability"] = bridge.jacobian.manipulability
        data["singular"] = bool(bridge.jacobian.singular)
    goal = bridge.goal
    if goal is not None:
        data["goal"] = {
            "mode": goal.mode,
            "state": goal.state,
            "active_joint": goal.active_joint,
            "progress": goal.progress,
            "message": goal.message,
            "distance_to_go": goal.distance_to_go,
            "path_deviation": goal.path_deviation,
        }
    return data


async def answer(bridge: ArmBridge, model: ScaraModel, text: str) -> dict[str, Any]:
    """The reply to one command from the page, or its refusal."""
    try:
        command = json.loads(text)
        if not isinstance(command, dict):
            raise RefusedError("a command is a JSON object")
        op = command.get("op")
        handler = HANDLERS.get(op)
        if handler is None:
            raise RefusedError(f"unknown command {op!r}")
        return {"type": op, **await handler(bridge, model, command)}
    except RefusedError as refusal:
        return {
            "type": "refused",
            "op": command.get("op") if isinstance(command, dict) else None,
            "message": str(refusal),
        }
    except json.JSONDecodeError:
        return {"type": "refused", "op": None, "message": "a command is a JSON object"}


def number(command: dict, key: str) -> float:
    """A finite number from the page's field ``key``."""
    value = command.get(key)
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise RefusedError(f"{key} = {value!r} is not a number") from None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RefusedError(f"{key} = {value!r} must be a finite number")
    return float(value)


def joints(model: ScaraModel, command: dict) -> list[float]:
    """Four joint values within the limits, from ``q1``..``q4``."""
    q = [number(command, f"q{k}") for k in range(1, 5)]
    problem = joint_vector_error(model, q)
    if problem:
        raise RefusedError(f"positions: {problem}")
    return q


def choice(command: dict, key: str, options, default: str) -> str:
    value = command.get(key, default)
    if value not in options:
        raise RefusedError(f"{key} {value!r} is not one of {', '.join(map(repr, options))}")
    return value


def point(command: dict) -> Point:
    return Point(x=number(command, "x"), y=number(command, "y"), z=number(command, "z"))


async def solve_ik(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    """Both elbow branches of the pose, each with its joints or the service's refusal."""
    target, yaw = point(command), number(command, "yaw")
    method = choice(command, "method", IK_METHODS, IK_METHODS[0])
    solutions = []
    for elbow in ELBOWS[:2]:
        request = SolveIK.Request(position=target, yaw=yaw, elbow=elbow, method=method)
        response = await bridge.call(bridge.ik, request)
        if response is None:
            raise RefusedError("scara_ik_service does not answer")
        entry = {"elbow": elbow, "success": response.success, "message": response.message}
        if response.success:
            entry["q"] = list(response.solution.position)
        solutions.append(entry)
    return {"solutions": solutions}


async def solve_fk(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    request = SolveFK.Request(positions=joints(model, command))
    response = await bridge.call(bridge.fk, request)
    if response is None:
        raise RefusedError("scara_ik_service does not answer")
    if not response.success:
        raise RefusedError(response.message)
    position = response.position
    return {"position": [position.x, position.y, position.z], "yaw": response.yaw}


def velocity_scaling(command: dict) -> float:
    scaling = number(command, "scaling")
    if not 0.0 < scaling <= 1.0:
        raise RefusedError(f"velocity_scaling = {scaling} must be in (0, 1]")
    return scaling


async def move(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    """A simultaneous or sequential move to joints or to a pose (checked first)."""
    mode = choice(command, "mode", MODES, MODES[0])
    scaling = velocity_scaling(command)
    if command.get("target") == "joints":
        goal = MoveJoints.Goal(positions=joints(model, command), mode=mode)
        client = bridge.move_joints
    else:
        elbow = choice(command, "elbow", ELBOWS, "")
        goal = MoveToPose.Goal(position=point(command), yaw=number(command, "yaw"), elbow=elbow)
        goal.mode, client = mode, bridge.move_to_pose
        solutions = (await solve_ik(bridge, model, command | {"method": IK_METHODS[0]}))[
            "solutions"
        ]
        wanted = [s for s in solutions if not elbow or s["elbow"] == elbow]
        if not any(s["success"] for s in wanted):
            raise RefusedError(wanted[0]["message"])  # the IK service's reason
    goal.velocity_scaling = scaling
    accepted, message = await bridge.send_goal(client, goal, mode)
    if not accepted:
        raise RefusedError(message)
    return {"accepted": True, "message": message}


async def move_linear(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    """A straight line of the tool to the pose of the pose fields; a rejected one says why
    (the line planned from the arm's last state under the default configuration)."""
    target, yaw, scaling = point(command), number(command, "yaw"), velocity_scaling(command)
    goal = MoveLinear.Goal(position=target, yaw=yaw, velocity_scaling=scaling)
    accepted, message = await bridge.send_goal(bridge.move_linear, goal, LINEAR)
    if not accepted:
        raise RefusedError(line_refusal(bridge, [target.x, target.y, target.z], yaw, scaling))
    return {"accepted": True, "message": message}


def line_refusal(bridge: ArmBridge, point: list[float], yaw: float, scaling: float) -> str:
    """Why the line to ``point`` and ``yaw`` from the arm's last joint state is refused."""
    goal = linear_goal(point, yaw, scaling)
    if isinstance(goal, Verdict):
        return goal.reason
    if bridge.q is not None:
        planned = plan_linear(LIMITS, JointSample.at_rest(bridge.q), goal)
        if not planned.success:
            return planned.reason
    return "the simulator rejected the line (its log says why)"


async def stop(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    return {"canceled": bridge.cancel()}


async def jog(bridge: ArmBridge, model: ScaraModel, command: dict) -> dict[str, Any]:
    """One velocity command (the page repeats it while a jog button is held)."""
    axis, speed = number(command, "axis"), number(command, "speed")
    joint = command.get("kind") == "joint"
    if axis not in range(4):  # a whole number 0 to 3: 2.7 is refused, not jogged as 2
        axes = "joint axis" if joint else "cartesian axis"
        bounds = "0 to 3" if joint else "0 (x) to 3 (yaw)"
        raise RefusedError(f"{axes} {command['axis']!r} must be {bounds}")
    axis = int(axis)
    if joint:
        limit = float(model.max_velocity[axis])
        if abs(speed) > limit:
            raise RefusedError(f"{JOINT_NAMES[axis]} speed {speed} is beyond its limit {limit:g}")
        velocity = [0.0] * 4
        velocity[axis] = speed
        bridge.publish_joint_velocity(velocity)
    else:
        linear = [0.0, 0.0, 0.0]
        if axis < 3:
            linear[axis] = speed
        bridge.publish_twist(linear, speed if axis == 3 else 0.0)
    return {"sent": True}


HANDLERS = {
    "ik": solve_ik,
    "fk": solve_fk,
    "move": move,
    "linear": move_linear,
    "stop": stop,
    "jog": jog,
}
