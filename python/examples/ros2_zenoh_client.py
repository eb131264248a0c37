"""The balbot bridge's ROS 2 side (``balbot bridge --ros2``), seen by a
client that follows rmw_zenoh's conventions with independent tools:
Python's ``eclipse-zenoh`` for the session and ``rosbags`` for CDR and
the type hashes (no ROS 2 installation).

    python3 python/examples/ros2_zenoh_client.py --connect tcp/127.0.0.1:7447 \
        --config deploy/zenoh/operator.json5 --read 10 --twist 0.2 --for-s 2

prints JSON lines: the ROS 2 graph's liveliness tokens, each JointState and
Odometry read, and how many Twists it sent on ``cmd_vel`` (with rmw_zenoh's
33-byte attachment: seq, source time, the publisher's GID).
"""

import argparse
import json
import os
import struct
import time

import zenoh
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_JAZZY)


def key(domain: int, topic: str, msgtype: str) -> str:
    pkg, _, name = msgtype.split("/")
    return f"{domain}/{topic}/{pkg}::msg::dds_::{name}_/{STORE.hash_rihs01(msgtype)}"


def session(connect: str, config_file: str):
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def tokens(s, domain: int):
    return sorted(str(r.ok.key_expr) for r in s.liveliness().get(f"@ros2_lv/{domain}/**", timeout=5.0) if r.ok)


def read(s, domain: int, count: int, timeout_s: float):
    subs = {
        "joint_states": (s.declare_subscriber(key(domain, "joint_states", "sensor_msgs/msg/JointState")), "sensor_msgs/msg/JointState"),
        "odom": (s.declare_subscriber(key(domain, "odom", "nav_msgs/msg/Odometry")), "nav_msgs/msg/Odometry"),
        "imu": (s.declare_subscriber(key(domain, "imu", "sensor_msgs/msg/Imu")), "sensor_msgs/msg/Imu"),
    }
    seen = {t: 0 for t in subs}
    deadline = time.monotonic() + timeout_s
    while min(seen.values()) < count and time.monotonic() < deadline:
        idle = True
        for topic, (sub, msgtype) in subs.items():
            sample = sub.try_recv()
            if sample is None:
                continue
            idle = False
            att = sample.attachment.to_bytes() if sample.attachment is not None else b""
            seq, stamp_ns, gid_len = struct.unpack_from("<qqB", att) if len(att) == 33 else (None, None, None)
            msg = STORE.deserialize_cdr(sample.payload.to_bytes(), msgtype)
            line = {"topic": topic, "attachment_seq": seq, "gid_len": gid_len}
            if topic == "joint_states":
                line.update(name=list(msg.name), position=list(msg.position), velocity=list(msg.velocity))
            elif topic == "odom":
                p = msg.pose.pose.position
                line.update(x=p.x, y=p.y, frame=msg.header.frame_id, child=msg.child_frame_id, v=msg.twist.twist.linear.x)
            else:
                o = msg.orientation
                line.update(q=[o.x, o.y, o.z, o.w], alpha_dot=msg.angular_velocity.y)
            print(json.dumps(line), flush=True)
            seen[topic] += 1
        if idle:
            time.sleep(0.002)
    if min(seen.values()) < count:
        raise SystemExit(f"read {seen} within {timeout_s} s, wanted {count} of each")


def twist(s, domain: int, v_m_s: float, for_s: float):
    Twist = STORE.types["geometry_msgs/msg/Twist"]
    Vector3 = STORE.types["geometry_msgs/msg/Vector3"]
    pub = s.declare_publisher(key(domain, "cmd_vel", "geometry_msgs/msg/Twist"))
    gid = os.urandom(16)
    sent = 0
    end = time.monotonic() + for_s
    while True:
        moving = time.monotonic() < end
        msg = Twist(linear=Vector3(x=v_m_s if moving else 0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0))
        sent += 1
        attachment = struct.pack("<qqB", sent, time.time_ns(), 16) + gid
        pub.put(bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/Twist")), attachment=attachment)
        if not moving:
            break
        time.sleep(0.1)
    print(json.dumps({"twists_sent": sent}), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", required=True)
    p.add_argument("--config")
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--read", type=int, default=0, help="read this many of each topic")
    p.add_argument("--twist", type=float, help="send cmd_vel at this forward speed [m/s]")
    p.add_argument("--for-s", type=float, default=2.0)
    a = p.parse_args()
    s = session(a.connect, a.config)
    try:
        print(json.dumps({"tokens": tokens(s, a.domain)}), flush=True)
        if a.read:
            read(s, a.domain, a.read, 15.0)
        if a.twist is not None:
            twist(s, a.domain, a.twist, a.for_s)
    finally:
        s.close()


if __name__ == "__main__":
    main()
