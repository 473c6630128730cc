"""The public API as a user's typed script uses it: type-checked (never run) by
``tests/test_typing.py``; each ``assert_type`` fails the check if a public signature loses or
changes its type."""

from __future__ import annotations

from typing import Any

import numpy as np
from typing_extensions import assert_type

import pdmp_cli as pdmp

demo = pdmp.read_trajectory("demo.bag", topic="/ee_pose", time_unit="ms")
assert_type(demo, pdmp.Trajectory)
assert_type(demo.q_wxyz, np.ndarray)

model = pdmp.fit(demo, method="qp", period=2.0, n_basis=60)
assert_type(model, pdmp.PeriodicQuaternionDmp)
several = pdmp.fit([demo, "other.csv", (demo.t_s, demo.q_wxyz)], segment="all")
assert_type(pdmp.fit(demo, options=pdmp.FitOptions(segment="all")), pdmp.PeriodicQuaternionDmp)
assert_type(pdmp.FitOptions(period=2.0).given(), dict[str, Any])
assert_type(several, pdmp.PeriodicQuaternionDmp)

out = model.rollout(cycles=3, rate=200.0, start=demo.q_wxyz[0])
assert_type(out, pdmp.Rollout)
starts = np.stack([demo.q_wxyz[0]] * 2)
assert_type(model.rollout_many(starts, n_samples=400, dt=0.005), list[pdmp.Rollout])

profile = pdmp.read_spd_profile("stiffness.csv")
assert_type(profile, pdmp.SpdDemo)
spd = pdmp.fit(profile, method="spd")
assert_type(spd, pdmp.SpdDmp)
carried = pdmp.fit(demo, stiffness=profile)
assert_type(carried, pdmp.PeriodicQuaternionDmp)

pdmp.save_model(model, "model.json")
loaded = pdmp.load_model("model.json")
assert_type(loaded, pdmp.Estimator)
assert_type(loaded.kind, str)
pdmp.write_trajectory(out, "replay.tum")

follower = pdmp.Follower(model, lead_s=0.1)
state = follower.step(0.0, demo.q_wxyz[0])
assert_type(state, pdmp.FollowState)
assert_type(pdmp.methods(), dict[str, str])

try:
    pdmp.fit([])
except pdmp.PdmpError as exc:
    assert_type(str(exc), str)
