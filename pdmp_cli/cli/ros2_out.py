"""``--ros2-out``: a rollout (``pdmp generate``) or followed states (``pdmp follow``) published
live as ROS 2 PoseStamped messages."""

from __future__ import annotations

from typing import Any

import typer

from pdmp_cli.cli import output

WAIT_FOR_SUBSCRIBER_S = 2.0
"""How long publishing waits for a subscriber to match before it starts anyway (a controller
already listening then receives the rollout from its first row)."""


def publish(
    replay: Any,
    state: dict,
    topic: str,
    frame_id: str,
    domain: int | None,
    stamp_start_s: float | None,
) -> None:
    """Publish each row of the rollout at its time: header stamp ``stamp_start_s`` (default:
    now) plus the row's time, the orientation and, for a pose model, the position."""
    import itertools
    import time

    from pdmp_cli.io import ros2

    publisher = publisher_of(topic, frame_id, domain)
    est = replay.est
    pieces = est.rollout_stream(
        chunk_samples=1 << 14, n_samples=replay.n, dt=replay.dt, frequency_scale=replay.scale,
        **state,
    )  # fmt: skip
    first = next(pieces)  # every refusal of the request comes before anything is published
    waited = time.monotonic() + WAIT_FOR_SUBSCRIBER_S
    while publisher.matched() == 0 and time.monotonic() < waited:
        time.sleep(0.01)
    if publisher.matched() == 0:
        output.info(
            f"no subscriber on {topic} after {WAIT_FOR_SUBSCRIBER_S:g} s; publishing anyway"
        )
    start_ns = time.time_ns() if stamp_start_s is None else round(stamp_start_s * 1e9)

    def rows():
        for piece in itertools.chain([first], pieces):
            positions = [None] * len(piece.t_s) if piece.p_xyz is None else piece.p_xyz
            for t, q, p in zip(piece.t_s.tolist(), piece.q_wxyz, positions, strict=True):
                yield t, (start_ns + round(t * 1e9), q, p)

    peak = [publisher.matched()]

    def send(row) -> None:
        publisher.publish(*row)
        output.PUBLISHED[0] += 1
        if output.PUBLISHED[0] % 256 == 0:
            peak[0] = max(peak[0], publisher.matched())

    paced = output.write_paced(rows(), replay.dt, send)
    output.info(
        f"published {paced['rows']} geometry_msgs/msg/PoseStamped on {topic} (domain "
        f"{ros2.domain_id(domain)}, frame_id {frame_id!r}) at {1 / replay.dt:.6g} Hz to "
        f"{max(peak[0], publisher.matched())} subscriber(s): lateness median "
        f"{paced['median_ms']:.3g} ms, p99 {paced['p99_ms']:.3g} ms; {paced['late']} row(s) "
        "later than one step"
    )


def publisher_of(topic: str, frame_id: str, domain: int | None):
    """The publisher of ``--ros2-out``, made before the input is read so that subscribers
    have matched it by the first row."""
    from pdmp_cli.io import ros2

    try:
        return ros2.PosePublisher(topic, frame_id=frame_id, domain=domain)
    except ros2.MissingExtra as exc:
        raise typer.BadParameter(str(exc), param_hint="--ros2-out") from None


def published(states, publisher, live, lead_s: float):
    """The followed states, each published as it passes: header stamp the input's (a live
    topic's ``origin_ns`` plus the row's time) plus ``lead_s``; for another input the wall
    clock at the first row plus the row's time."""
    import time

    topic, frame_id = publisher.topic, publisher.frame_id
    origin = None
    count = peak = 0
    for s in states:
        if origin is None:
            origin = live.origin_ns if live is not None else time.time_ns()
        publisher.publish(origin + round((s.t_s + lead_s) * 1e9), s.q_wxyz, s.p_xyz)
        count += 1
        output.PUBLISHED[0] += 1
        if count % 256 == 1:
            peak = max(peak, publisher.matched())
        yield s
    output.info(
        f"published {count} geometry_msgs/msg/PoseStamped on {topic} (frame_id {frame_id!r}) "
        f"to {max(peak, publisher.matched())} subscriber(s)"
    )
