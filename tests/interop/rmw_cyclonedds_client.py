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
    trigger: {"success": bool, "message": str}

    python rmw_cyclonedds_client.py params --node /scanner/line_matcher --get max_pending,method --describe max_pending
    python rmw_cyclonedds_client.py trigger --service /scanner/stereo_capture/capture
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
from cyclonedds.idl.types import float64, int64, sequence, uint8, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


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


QOS = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)


def value_of(v: ParameterValue):
    return {1: v.bool_value, 2: v.integer_value, 3: v.double_value, 4: v.string_value}.get(v.type)


class Caller:
    """One service of the node, called as rmw_cyclonedds calls it."""

    def __init__(self, dp, service: str, req_type, resp_type):
        """`service`: the fully qualified service name, e.g. /scanner/line_matcher/get_parameters."""
        self.writer = DataWriter(dp, Topic(dp, f"rq{service}Request", req_type), qos=QOS)
        self.reader = DataReader(dp, Topic(dp, f"rr{service}Reply", resp_type), qos=QOS)
        self.service = service

    def call(self, request, deadline: float):
        request.guid = random.getrandbits(63)
        request.seq = 1
        while time.monotonic() < deadline:
            # Both ends matched: the request can reach the server and its reply us.
            if self.writer.get_matched_subscriptions() and self.reader.get_matched_publications():
                self.writer.write(request)
                resend = time.monotonic() + 1.0
                while time.monotonic() < min(resend, deadline):
                    for r in self.reader.take(N=16):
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0)
    sub = ap.add_subparsers(dest="mode", required=True)
    p = sub.add_parser("params", help="list, get and describe a node's parameters")
    p.add_argument("--node", required=True, help="fully qualified node name, e.g. /scanner/line_matcher")
    p.add_argument("--get", default="", help="comma-separated names to get")
    p.add_argument("--describe", default="", help="comma-separated names to describe")
    t = sub.add_parser("trigger", help="call a std_srvs/Trigger service")
    t.add_argument("--service", required=True, help="fully qualified service name, e.g. /scanner/stereo_capture/capture")
    args = ap.parse_args()
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    deadline = time.monotonic() + args.timeout
    try:
        out = params(dp, args, deadline) if args.mode == "params" else trigger(dp, args, deadline)
    except TimeoutError as e:
        print(json.dumps({"error": str(e)}), flush=True)
        return 1
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
