#!/usr/bin/env python3
"""Service calls as rmw_cyclonedds_cpp makes them, from Eclipse Cyclone DDS's
Python binding: an independent peer of a node's services, standing in for `ros2
param` and `ros2 service call` on a ROS 2 system with RMW_IMPLEMENTATION=rmw_cyclonedds_cpp.

rmw_cyclonedds puts a request header in front of each request and reply payload
(`cdds_request_header_t { uint64 guid; int64 seq; }`, rmw_cyclonedds_cpp
src/serdata.hpp) on the topics `rq/<node>/<service>Request` and
`rr/<node>/<service>Reply` with the types `<pkg>::srv::dds_::<Srv>_Request_`
/ `_Response_`. This client does the same, sends each request (again every
second until answered), takes the reply whose header echoes its guid and
sequence number, and prints one JSON object:

    params:  {"list": [names...], "get": {name: value...}, "describe": [{name, type, description, ...}...]}
             with --set: also "set": [{name, successful, reason}...], "events": [{node, stamp_ns, changed: {name: value}}...]
             (/parameter_events) and "get_after_set": {name: value...}
    trigger: {"success": bool, "message": str}
    action:  {"accepted": bool, "feedback": [[captured, expected]...], "status": int, "scan_id": str, ...}
    lifecycle: {"initial": [id, label], "states": [[id, label]...], "transitions": [[id, label, start, goal]...],
             "steps": [{"label", "success", "state": [id, label], "transitions": [[id, label, start, goal]...]}...],
             "events": [[transition id, label, start id, goal id, timestamp ns]...]} (~/transition_event)

    python rmw_cyclonedds_client.py params --node /scanner/line_matcher --get max_pending,method --describe max_pending
    python rmw_cyclonedds_client.py trigger --service /scanner/stereo_capture/capture
    python rmw_cyclonedds_client.py action --action /scanner/stereo_capture/scan
    python rmw_cyclonedds_client.py lifecycle --node /scanner/gan_refiner --steps configure,activate
"""

import argparse
import json
import os
import random
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int8, int64, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2_types import Time


def _default(f):
    return field(default_factory=f)


# rcl_interfaces/msg (Jazzy), field for field.
@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64 = 0.0
    to_value: float64 = 0.0
    step: float64 = 0.0


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64 = 0
    to_value: int64 = 0
    step: uint64 = 0


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: sequence[FloatingPointRange] = _default(list)
    integer_range: sequence[IntegerRange] = _default(list)


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8 = 0
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[uint8] = b""
    bool_array_value: sequence[bool] = _default(list)
    integer_array_value: sequence[int64] = _default(list)
    double_array_value: sequence[float64] = _default(list)
    string_array_value: sequence[str] = _default(list)


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str] = _default(list)
    prefixes: sequence[str] = _default(list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = _default(ParameterValue)


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time = _default(Time)
    node: str = ""
    new_parameters: sequence[Parameter] = _default(list)
    changed_parameters: sequence[Parameter] = _default(list)
    deleted_parameters: sequence[Parameter] = _default(list)


# rcl_interfaces/srv with rmw_cyclonedds's request header in front.
@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    prefixes: sequence[str] = _default(list)
    depth: uint64 = 0


@dataclass
class ListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    result: ListParametersResult = _default(ListParametersResult)


@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = _default(list)


@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    values: sequence[ParameterValue] = _default(list)


@dataclass
class DescribeParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = _default(list)


@dataclass
class DescribeParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    values: sequence[ParameterDescriptor] = _default(list)


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    parameters: sequence[Parameter] = _default(list)


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    results: sequence[SetParametersResult] = _default(list)


# std_srvs/srv/Trigger with the header.
@dataclass
class TriggerRequest(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class TriggerResponse(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    success: bool = False
    message: str = ""


# linematch_msgs/action/Scan as rmw maps an action: two services and a feedback topic.
@dataclass
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: array[uint8, 16] = _default(lambda: [0] * 16)


@dataclass
class ScanGoal(IdlStruct, typename="linematch_msgs::action::dds_::Scan_Goal_"):
    object: str = ""


@dataclass
class ScanResult(IdlStruct, typename="linematch_msgs::action::dds_::Scan_Result_"):
    scan_id: str = ""
    frame_count: uint32 = 0
    dropped_frames: uint32 = 0
    message: str = ""


@dataclass
class ScanFeedback(IdlStruct, typename="linematch_msgs::action::dds_::Scan_Feedback_"):
    frames_captured: uint32 = 0
    frames_expected: uint32 = 0


@dataclass
class ScanSendGoalRequest(IdlStruct, typename="linematch_msgs::action::dds_::Scan_SendGoal_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    goal_id: UUID = _default(UUID)
    goal: ScanGoal = _default(ScanGoal)


@dataclass
class ScanSendGoalResponse(IdlStruct, typename="linematch_msgs::action::dds_::Scan_SendGoal_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    accepted: bool = False
    stamp: Time = _default(Time)


@dataclass
class ScanGetResultRequest(IdlStruct, typename="linematch_msgs::action::dds_::Scan_GetResult_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    goal_id: UUID = _default(UUID)


@dataclass
class ScanGetResultResponse(IdlStruct, typename="linematch_msgs::action::dds_::Scan_GetResult_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    status: int8 = 0
    result: ScanResult = _default(ScanResult)


@dataclass
class ScanFeedbackMessage(IdlStruct, typename="linematch_msgs::action::dds_::Scan_FeedbackMessage_"):
    goal_id: UUID = _default(UUID)
    feedback: ScanFeedback = _default(ScanFeedback)


# lifecycle_msgs (Jazzy), field for field, and its services with the header.
@dataclass
class LcState(IdlStruct, typename="lifecycle_msgs::msg::dds_::State_"):
    id: uint8 = 0
    label: str = ""


@dataclass
class LcTransition(IdlStruct, typename="lifecycle_msgs::msg::dds_::Transition_"):
    id: uint8 = 0
    label: str = ""


@dataclass
class TransitionDescription(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionDescription_"):
    transition: LcTransition = _default(LcTransition)
    start_state: LcState = _default(LcState)
    goal_state: LcState = _default(LcState)


@dataclass
class TransitionEvent(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionEvent_"):
    timestamp: uint64 = 0
    transition: LcTransition = _default(LcTransition)
    start_state: LcState = _default(LcState)
    goal_state: LcState = _default(LcState)


@dataclass
class ChangeStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    transition: LcTransition = _default(LcTransition)


@dataclass
class ChangeStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    success: bool = False


@dataclass
class GetStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class GetStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    current_state: LcState = _default(LcState)


@dataclass
class GetAvailableStatesRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableStates_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class GetAvailableStatesResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableStates_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    available_states: sequence[LcState] = _default(list)


@dataclass
class GetAvailableTransitionsRequest(IdlStruct,
                                     typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class GetAvailableTransitionsResponse(IdlStruct,
                                      typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    available_transitions: sequence[TransitionDescription] = _default(list)


QOS = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)


def value_of(v: ParameterValue):
    return {1: v.bool_value, 2: v.integer_value, 3: v.double_value, 4: v.string_value}.get(v.type)


def value_from_text(text: str) -> ParameterValue:
    """A value as `ros2 param set` reads one (YAML scalar): bool, integer, double or string."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return ParameterValue(type=1, bool_value=low == "true")
    try:
        return ParameterValue(type=2, integer_value=int(text))
    except ValueError:
        pass
    try:
        return ParameterValue(type=3, double_value=float(text))
    except ValueError:
        return ParameterValue(type=4, string_value=text)


# rclcpp's ParameterEventsQoS: reliable, volatile, keep last 1000.
EVENTS_QOS = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(1000),
)


def valid(samples):
    """The samples with data (a writer that goes away shows up as an InvalidSample)."""
    return [x for x in samples if not isinstance(x, InvalidSample)]


class Caller:
    """One service of the node, called as rmw_cyclonedds calls it."""

    def __init__(self, dp, service: str, req_type, resp_type):
        """`service`: the fully qualified service name, e.g. /scanner/line_matcher/get_parameters."""
        self.writer = DataWriter(dp, Topic(dp, f"rq{service}Request", req_type), qos=QOS)
        self.reader = DataReader(dp, Topic(dp, f"rr{service}Reply", resp_type), qos=QOS)
        self.service = service

    def matched(self) -> bool:
        """Both ends matched: the request can reach the server and its reply us."""
        return bool(self.writer.get_matched_subscriptions() and self.reader.get_matched_publications())

    def call(self, request, deadline: float):
        request.guid = random.getrandbits(63)
        request.seq = 1
        while time.monotonic() < deadline:
            if self.matched():
                self.writer.write(request)
                resend = time.monotonic() + 1.0
                while time.monotonic() < min(resend, deadline):
                    for r in valid(self.reader.take(N=16)):
                        if r.guid == request.guid and r.seq == request.seq:
                            return r
                    time.sleep(0.02)
                request.seq += 1
            else:
                time.sleep(0.05)
        raise TimeoutError(f"{self.service}: no reply")


def params(dp, args, deadline: float) -> dict:
    split = lambda s: [x for x in s.split(",") if x]
    out = {}
    c = Caller(dp, f"{args.node}/list_parameters", ListParametersRequest, ListParametersResponse)
    out["list"] = list(c.call(ListParametersRequest(prefixes=[], depth=0), deadline).result.names)
    c = Caller(dp, f"{args.node}/get_parameters", GetParametersRequest, GetParametersResponse)
    names = split(args.get)
    r = c.call(GetParametersRequest(names=names), deadline)
    out["get"] = {n: value_of(v) for n, v in zip(names, r.values)}
    if args.set:
        # As `ros2 param set NODE NAME VALUE`, one call per parameter, with
        # /parameter_events read meanwhile (as `ros2 param` users watch it).
        events = DataReader(dp, Topic(dp, "rt/parameter_events", ParameterEvent), qos=EVENTS_QOS)
        c = Caller(dp, f"{args.node}/set_parameters", SetParametersRequest, SetParametersResponse)
        while not events.get_matched_publications():
            if time.monotonic() > deadline:
                raise TimeoutError("/parameter_events: no publisher matched")
            time.sleep(0.05)
        out["set"] = []
        for item in split(args.set):
            name, _, text = item.partition("=")
            r = c.call(SetParametersRequest(parameters=[Parameter(name=name, value=value_from_text(text))]), deadline)
            out["set"].append({"name": name, "successful": r.results[0].successful, "reason": r.results[0].reason})
        # The events of the successful sets, waited for at most 5 s.
        want = sum(1 for s in out["set"] if s["successful"])
        out["events"] = []
        until = min(deadline, time.monotonic() + 5.0)
        while time.monotonic() < until:
            for e in valid(events.take(N=100)):
                if e.node == args.node:
                    out["events"].append({
                        "node": e.node,
                        "stamp_ns": e.stamp.sec * 1_000_000_000 + e.stamp.nanosec,
                        "changed": {p.name: value_of(p.value) for p in e.changed_parameters},
                    })
            if len(out["events"]) >= want:
                break
            time.sleep(0.02)
        c = Caller(dp, f"{args.node}/get_parameters", GetParametersRequest, GetParametersResponse)
        r = c.call(GetParametersRequest(names=names), deadline)
        out["get_after_set"] = {n: value_of(v) for n, v in zip(names, r.values)}
    c = Caller(dp, f"{args.node}/describe_parameters", DescribeParametersRequest, DescribeParametersResponse)
    r = c.call(DescribeParametersRequest(names=split(args.describe)), deadline)
    out["describe"] = [
        {
            "name": d.name,
            "type": d.type,
            "description": d.description,
            "additional_constraints": d.additional_constraints,
            "read_only": d.read_only,
            "integer_range": [[x.from_value, x.to_value, x.step] for x in d.integer_range],
            "floating_point_range": [[x.from_value, x.to_value, x.step] for x in d.floating_point_range],
        }
        for d in r.values
    ]
    return out


def trigger(dp, args, deadline: float) -> dict:
    r = Caller(dp, args.service, TriggerRequest, TriggerResponse).call(TriggerRequest(), deadline)
    return {"success": r.success, "message": r.message}


def action(dp, args, deadline: float) -> dict:
    """One goal of the Scan action: send it, count its feedback, get its result."""
    base = args.action
    feedback = DataReader(dp, Topic(dp, f"rt{base}/_action/feedback", ScanFeedbackMessage), qos=QOS)
    sent = Caller(dp, f"{base}/_action/send_goal", ScanSendGoalRequest, ScanSendGoalResponse)
    res = Caller(dp, f"{base}/_action/get_result", ScanGetResultRequest, ScanGetResultResponse)
    # As rclcpp's wait_for_action_server: every entity of the action matched before
    # the goal goes out. A get_result service discovered only after the goal was
    # accepted can miss a short goal's server (regression: under CI load discovery
    # took longer than the 1 s scan plus the capture's linger, "get_result: no reply").
    while not (feedback.get_matched_publications() and sent.matched() and res.matched()):
        if time.monotonic() > deadline:
            raise TimeoutError(f"{base}: the action server's feedback, send_goal and get_result did not all match")
        time.sleep(0.05)
    goal_id = UUID(uuid=[random.getrandbits(8) for _ in range(16)])
    r = sent.call(ScanSendGoalRequest(goal_id=goal_id, goal=ScanGoal(object=args.object)), deadline)
    out = {"accepted": r.accepted, "feedback": []}
    if not r.accepted:
        return out
    # The result service answers once the goal has ended (ROS 2 semantics), or at
    # once for a goal that has ended (--result-delay-s asks only then).
    time.sleep(args.result_delay_s)
    g = res.call(ScanGetResultRequest(goal_id=goal_id), deadline)
    for f in valid(feedback.take(N=1000)):
        if list(f.goal_id.uuid) == list(goal_id.uuid):
            out["feedback"].append([f.feedback.frames_captured, f.feedback.frames_expected])
    out.update(status=g.status, scan_id=g.result.scan_id, frame_count=g.result.frame_count,
               dropped_frames=g.result.dropped_frames, message=g.result.message)
    return out


def lifecycle(dp, args, deadline: float) -> dict:
    """As `ros2 lifecycle get / list / set`: the state, the states and transitions,
    then each of --steps by label (with the id of the available transition of
    that label, as `ros2 lifecycle set` sends it; 0 when there is none, so the
    node itself refuses it), with ~/transition_event read all the while."""
    node = args.node
    events = DataReader(dp, Topic(dp, f"rt{node}/transition_event", TransitionEvent), qos=QOS)
    get = Caller(dp, f"{node}/get_state", GetStateRequest, GetStateResponse)
    states = Caller(dp, f"{node}/get_available_states", GetAvailableStatesRequest, GetAvailableStatesResponse)
    trans = Caller(dp, f"{node}/get_available_transitions", GetAvailableTransitionsRequest,
                   GetAvailableTransitionsResponse)
    change = Caller(dp, f"{node}/change_state", ChangeStateRequest, ChangeStateResponse)
    while not events.get_matched_publications():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{node}/transition_event: no publisher matched")
        time.sleep(0.05)
    st = lambda s: [s.id, s.label]
    tr = lambda d: [d.transition.id, d.transition.label, d.start_state.id, d.goal_state.id]
    out = {"initial": st(get.call(GetStateRequest(), deadline).current_state)}
    out["states"] = [st(s) for s in states.call(GetAvailableStatesRequest(), deadline).available_states]
    available = trans.call(GetAvailableTransitionsRequest(), deadline).available_transitions
    out["transitions"] = [tr(d) for d in available]
    out["steps"] = []
    got = []
    for label in [x for x in args.steps.split(",") if x]:
        tid = next((d.transition.id for d in available if d.transition.label == label), 0)
        r = change.call(ChangeStateRequest(transition=LcTransition(id=tid, label=label)), deadline)
        step = {"label": label, "success": r.success}
        try:
            # A node exits after its shutdown, answering only while it lingers.
            until = min(deadline, time.monotonic() + 3.0) if label == "shutdown" and r.success else deadline
            step["state"] = st(get.call(GetStateRequest(), until).current_state)
            available = trans.call(GetAvailableTransitionsRequest(), until).available_transitions
            step["transitions"] = [tr(d) for d in available]
        except TimeoutError:
            if label != "shutdown":
                raise
            step["state"] = None
        out["steps"].append(step)
        got.extend(valid(events.take(N=100)))
    # The events of the last steps: until none came for 1 s (at most 5 s).
    quiet_until = min(deadline, time.monotonic() + 1.0)
    until = min(deadline, time.monotonic() + 5.0)
    while time.monotonic() < min(quiet_until, until):
        new = valid(events.take(N=100))
        if new:
            got.extend(new)
            quiet_until = time.monotonic() + 1.0
        time.sleep(0.02)
    out["events"] = [[e.transition.id, e.transition.label, e.start_state.id, e.goal_state.id, e.timestamp]
                     for e in got]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0)
    sub = ap.add_subparsers(dest="mode", required=True)
    p = sub.add_parser("params", help="list, get and describe a node's parameters")
    p.add_argument("--node", required=True, help="fully qualified node name, e.g. /scanner/line_matcher")
    p.add_argument("--get", default="", help="comma-separated names to get")
    p.add_argument("--describe", default="", help="comma-separated names to describe")
    p.add_argument("--set", default="",
                   help="comma-separated NAME=VALUE to set (as ros2 param set; VALUE read as bool, int, float or string), "
                        "then /parameter_events and the --get names again")
    t = sub.add_parser("trigger", help="call a std_srvs/Trigger service")
    t.add_argument("--service", required=True, help="fully qualified service name, e.g. /scanner/stereo_capture/capture")
    a = sub.add_parser("action", help="send one goal of linematch_msgs/action/Scan and wait for its result")
    a.add_argument("--action", required=True, help="fully qualified action name, e.g. /scanner/stereo_capture/scan")
    a.add_argument("--object", default="", help="the goal's object (empty = the configured one)")
    a.add_argument("--result-delay-s", type=float, default=0.0,
                   help="wait this long after the goal is accepted before asking for its result")
    lc = sub.add_parser("lifecycle", help="get a managed node's state and transitions, then change its state")
    lc.add_argument("--node", required=True, help="fully qualified node name, e.g. /scanner/gan_refiner")
    lc.add_argument("--steps", default="", help="comma-separated transition labels to request in order")
    args = ap.parse_args()
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    deadline = time.monotonic() + args.timeout
    try:
        out = {"params": params, "trigger": trigger, "action": action, "lifecycle": lifecycle}[args.mode](dp, args, deadline)
    except TimeoutError as e:
        print(json.dumps({"error": str(e)}), flush=True)
        return 1
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
