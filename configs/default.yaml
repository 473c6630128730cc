# pdmp fit: every option with its built-in default. Generated from the method schemas
# (pdmp_cli/core/methods/__init__.py) by `python -m pdmp_cli.io.config`; a test keeps
# them equal.
# Copy it, change what you need, and pass it with --config; command-line flags override
# it. Units: seconds and radians. Quaternions are [w, x, y, z]. null: the rule in the
# comment.

# Formulation: rmp (RMP-DMP: a classic periodic DMP in the tangent space at a centre); qp (QP-DMP:
# a periodic DMP integrated directly on unit quaternions); spd (SPD-DMP: a periodic DMP of a
# symmetric positive-definite matrix profile (stiffness, damping) in the affine-invariant tangent
# space at its mean). One of rmp, qp, spd.
method: rmp

# Period of the demonstration in seconds. A number in [0.001, 1e+06]. null: estimated from several
# cycles, or one closed cycle.
period: null

# Phase of each sample: 2 pi t / period, or the adaptive oscillator's (for a demonstration whose
# speed drifts). One of time, oscillator.
phase: time

# auto: fit the steady rhythmic part of a recording with a still or non-rhythmic head or tail (a
# note names it); all: every sample. One of auto, all.
segment: auto

# Fit a demonstration pdmp would refuse as beyond the methods' reach (e.g. full revolutions), with
# a warning. True or false.
force: false

# Learn the positions of a pose demonstration too (a model of the pose). True or false.
position: true

# Damping gain alpha_z of the transformation system. A number in (0, 10000].
alpha_z: 48.0

# Stiffness gain beta_z. A number in (0, 10000]. null: alpha_z / 4 (critical damping).
beta_z: null

# Number of von Mises kernels N. An integer in [3, 1000]. null: rmp: 50; qp: 50; spd: 100.
n_basis: null

# Kernel width h of psi_i = exp(h (cos(phi - c_i) - 1)). A number in (0, 1e+06]. null: 2.5 N.
h: null

# Amplitude modulation r (diagonal of A_r), per axis. (rmp, qp only) A number or 3 numbers, each
# in [0.001, 1000]. null: 1.
amplitude: null

# Weights: lstsq (global least squares), lwr (locally weighted regression) or rls (recursive least
# squares over the samples in time order, with forgetting). One of lstsq, lwr, rls.
regression: lstsq

# Ridge penalty ridge * ‖w‖² of lstsq. A number in [0, 1e+06].
ridge: 0.0

# Forgetting factor lambda of rls (1: no forgetting). A number in [0.5, 1].
forgetting: 0.994

# Fourier harmonics kept when smoothing the demonstration (fewer smooth more noise). An integer in
# [1, 500]. null: chosen by generalised cross-validation, up to min(N / 2, (samples per cycle - 1)
# / 2).
harmonics: null

# Integration steps per output sample. An integer in [1, 1000]. null: chosen from the stiffness
# and the step.
substeps: null

# Integrator: rmp: exact (exact linear step, quadratic hold of the forcing term) or euler (the
# paper's explicit Euler); qp: rkmk4 (Runge-Kutta-Munthe-Kaas, order 4, on the sphere) or euler
# (the paper's scheme); spd: exact (exact linear step, quadratic hold of the forcing term) or
# euler (the paper's explicit Euler). One of exact, euler, rkmk4. null: rmp: exact; qp: rkmk4;
# spd: exact.
integrator: null

# Tangent-space centre mu: the mean of the demonstration's path, its first sample, or a
# quaternion. (rmp only) Mean, first or a unit quaternion w,x,y,z. null: mean.
centre: null

# Goal orientation g: the mean of the demonstration's path, the identity, or a quaternion. (qp
# only) Mean, identity or a unit quaternion w,x,y,z. null: mean.
goal: null

# Matrix size n of an SPD profile. (spd only) An integer in [2, 6]. null: from the demonstration's
# columns.
size: null
