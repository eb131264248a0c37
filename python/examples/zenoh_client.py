"""A balbot robot from another machine with nothing but Python's Zenoh.

Reads the state telemetry its bridge publishes (``balbot bridge``) and,
given an operator's credentials, sends motion commands: the bytes are the
wire's own (``docs/bridge.md``), decoded with the Python kit's ctypes
structures (``python/requirements.txt`` installs ``eclipse-zenoh``). No
shared memory is touched: the robot may be on any machine Zenoh reaches.

    python3 python/examples/zenoh_client.py --connect tcp/127.0.0.1:7447 \
        --config deploy/zenoh/viewer.json5 --instance robot0 --states 10

prints one JSON line per state; ``--velocity 0.1 --for-s 2`` (operator
credentials) drives the robot at 0.1 m/s for 2 s, kept alive every 100 ms.
"""

import argparse
import ctypes
import json
import os
import sys
import time

import zenoh

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from balbot_wire import MotionCommand, MotionMode, StateSample  # noqa: E402

STATE_ENCODING = "application/octet-stream;balbot::StateSample::v3"
COMMAND_ENCODING = "application/octet-stream;balbot::RemoteCommand::v1"


class RemoteCommand(ctypes.Structure):
    """``balbot::RemoteCommand::v1``: a client id, then a MotionCommand (88 bytes)."""

    _fields_ = [("client_id", ctypes.c_uint8 * 16), ("command", MotionCommand)]


def session(connect: str, config_file: str):
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def read_states(s, instance: str, count: int, timeout_s: float):
    sub = s.declare_subscriber(f"balbot/{instance}/state")
    deadline = time.monotonic() + timeout_s
    seen = 0
    while seen < count and time.monotonic() < deadline:
        sample = sub.try_recv()
        if sample is None:
            time.sleep(0.002)
            continue
        encoding = str(sample.encoding)
        if encoding != STATE_ENCODING:
            raise SystemExit(f"balbot/{instance}/state carries {encoding}, this client reads {STATE_ENCODING}")
        state = StateSample.from_buffer_copy(sample.payload.to_bytes())
        print(json.dumps({"seq": state.seq, "plant_time_ns": state.plant_time_ns, "q": list(state.q)}), flush=True)
        seen += 1
    if seen < count:
        raise SystemExit(f"only {seen} of {count} states within {timeout_s} s")


def drive(s, instance: str, v_m_s: float, for_s: float):
    pub = s.declare_publisher(f"balbot/{instance}/command", encoding=zenoh.Encoding(COMMAND_ENCODING))
    client_id = os.urandom(16)
    seq = 0
    end = time.monotonic() + for_s
    while True:
        seq += 1
        moving = time.monotonic() < end
        cmd = MotionCommand(
            seq=seq,
            publish_time_ns=time.time_ns(),
            mode=MotionMode.VELOCITY if moving else MotionMode.HOLD,
            v_m_s=v_m_s if moving else 0.0,
        )
        rc = RemoteCommand(command=cmd)
        ctypes.memmove(rc.client_id, client_id, 16)
        pub.put(bytes(rc))
        if not moving:
            return
        time.sleep(0.1)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", required=True, help="the bridge's endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--config", help="a Zenoh client configuration (credentials)")
    p.add_argument("--instance", default="robot0")
    p.add_argument("--states", type=int, default=0, help="print this many states")
    p.add_argument("--velocity", type=float, help="drive at this speed [m/s]")
    p.add_argument("--for-s", type=float, default=2.0)
    p.add_argument("--timeout", type=float, default=10.0)
    a = p.parse_args()
    assert ctypes.sizeof(RemoteCommand) == 88
    s = session(a.connect, a.config)
    try:
        if a.states:
            read_states(s, a.instance, a.states, a.timeout)
        if a.velocity is not None:
            drive(s, a.instance, a.velocity, a.for_s)
    finally:
        s.close()


if __name__ == "__main__":
    main()
