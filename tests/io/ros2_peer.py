"""A real DDS peer for the live ROS 2 tests, run as its own process: it publishes the messages of
one topic of a ROS 2 recording (their CDR bytes, decoded into the topic's DDS type), or
subscribes to a topic and prints what arrives as JSON lines.

    python ros2_peer.py publish FILE TOPIC --rate HZ [--reliable] [--stall-after N --stall-s S]
                                              [--zero-every K] [--shift-after N --shift-s S]
                                              [--batch K] [--glitch-at N --glitch-s S]
    python ros2_peer.py subscribe TOPIC --count N [--timeout S]

``--batch K`` sends K messages at once every K/HZ seconds; ``--glitch-at N`` stamps message N
alone ``--glitch-s`` later; ``--count N`` sends the first N. The publisher waits for a
subscriber, publishes (after a stall its header stamps go on by the stall, as a live sensor's
do), then waits for its messages to be taken; it prints "ready" (subscriber) and "done N"
(publisher) on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def publish(args) -> None:
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from pdmp_cli.io import ros2
    from pdmp_cli.io.recordings import open_recording

    with open_recording(Path(args.file), args.file) as rec:
        msgtype = rec.topics[args.topic].msgtype
        raws = [data for _, data in rec.raw(args.topic)][: args.count]
    cls = ros2.idl_type(msgtype)
    dp = ros2.participant(None)
    topic = Topic(dp, ros2.dds_topic(args.topic), cls)
    qos = ros2.endpoint_qos(msgtype, reliable=args.reliable, depth=max(10, len(raws)))
    writer = DataWriter(dp, topic, qos=qos)
    end = time.monotonic() + 20
    while not writer.get_matched_subscriptions() and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.2)  # the reader's side of the match settles too
    start = time.monotonic()
    paused = 0.0
    for i, data in enumerate(raws):
        if args.stall_after is not None and i == args.stall_after:
            time.sleep(args.stall_s)
            paused = args.stall_s
        wait = start + paused + (i - i % args.batch) / args.rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        sample = cls.deserialize(data)
        shift = paused + (args.shift_s if args.shift_after is not None and i >= args.shift_after
                          else 0.0) + (args.glitch_s if i == args.glitch_at else 0.0)  # fmt: skip
        if shift:  # a live sensor's stamps go on through a silence; a restart's go back
            stamp = sample.header.stamp
            ns = stamp.sec * 1_000_000_000 + stamp.nanosec + round(shift * 1e9)
            stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)
        if args.zero_every and i % args.zero_every == args.zero_every - 1:
            q = sample.orientation if hasattr(sample, "orientation") else sample.pose.orientation
            q.w = q.x = q.y = q.z = 0.0
        writer.write(sample)
    if args.reliable:
        from cyclonedds.util import duration

        writer.wait_for_acks(duration(seconds=60))  # every subscriber has them all
    time.sleep(0.5)
    print("done", len(raws), flush=True)


def subscribe(args) -> None:
    from pdmp_cli.io.ros2_topic import LiveTopic

    live = LiveTopic(args.topic, "geometry_msgs/msg/PoseStamped", reliable=True)
    print("ready", flush=True)
    from rosbags.typesys import Stores, get_typestore

    from pdmp_cli.io.messages import decode_poses

    store = get_typestore(Stores.ROS2_HUMBLE)
    got = 0
    end = time.monotonic() + args.timeout
    while got < args.count and time.monotonic() < end:
        batch = live.take(0.1)
        poses = decode_poses(
            "geometry_msgs/msg/PoseStamped",
            [d for _, d in batch],
            lambda d: store.deserialize_cdr(d, "geometry_msgs/msg/PoseStamped"),
        )
        for pose in poses:
            print(json.dumps({"stamp_ns": pose.stamp_ns, "q": pose.q_wxyz,
                              "frame": pose.frame}), flush=True)  # fmt: skip
            got += 1


def main() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="mode", required=True)
    p = sub.add_parser("publish")
    p.add_argument("file")
    p.add_argument("topic")
    p.add_argument("--rate", type=float, default=200.0)
    p.add_argument("--reliable", action="store_true")
    p.add_argument("--stall-after", type=int)
    p.add_argument("--stall-s", type=float, default=0.0)
    p.add_argument("--zero-every", type=int, default=0)
    p.add_argument("--batch", type=int, default=1)
    p.add_argument("--count", type=int)
    p.add_argument("--glitch-at", type=int)
    p.add_argument("--glitch-s", type=float, default=0.0)
    p.add_argument("--shift-after", type=int)
    p.add_argument("--shift-s", type=float, default=0.0)
    s = sub.add_parser("subscribe")
    s.add_argument("topic")
    s.add_argument("--count", type=int, required=True)
    s.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()
    (publish if args.mode == "publish" else subscribe)(args)


if __name__ == "__main__":
    sys.exit(main())
