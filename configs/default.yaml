# pdmp fit: every hyperparameter with its built-in default (a test keeps this file and the code in
# step). Copy it, change what you need, and pass it with --config; command-line flags override it.
# Units: seconds and radians. Quaternions are w,x,y,z.

# Which formulation: rmp (RMP-DMP, a classic periodic DMP in the tangent space at a centre) or
# qp (QP-DMP, integrated directly on unit quaternions). Both reach the same accuracy.
method: rmp

# Period of the demonstration in seconds. null: the demonstration is one closed cycle and its
# period is its span plus one sample step. Set it for a recording of several cycles.
period: null

# Transformation system: damping alpha_z and stiffness beta_z (null: alpha_z / 4, critically
# damped). Larger alpha_z converges faster to the cycle from a perturbed start.
alpha_z: 48.0
beta_z: null

# Forcing term: N von Mises kernels psi_i = exp(h (cos(phi - c_i) - 1)), c_i = 2 pi i / N.
# h null means 2.5 N. More kernels follow sharper motions.
n_basis: 50
h: null

# Amplitude modulation r (A_r): one number or three (per tangent/angular axis).
amplitude: 1.0

# Weights: lstsq (global least squares on the normalised basis, ~30x more accurate), lwr
# (classic locally weighted regression), or rls (LWR's recursive form over the samples in time
# order, with forgetting factor lambda, as in Gams et al. 2009; lambda = 1 is plain LWR).
# ridge adds ridge * |w|^2 to lstsq.
regression: lstsq
ridge: 0.0
forgetting: 0.994

# Fourier harmonics kept when smoothing the demonstration before differentiating.
# null: min(N / 2, (samples per cycle - 1) / 2). Fewer harmonics smooth more noise away.
harmonics: null

# Integrator. rmp: exact (exact linear step with a quadratic hold of the forcing term) or euler;
# qp: rkmk4 (Runge-Kutta-Munthe-Kaas, order 4, on the sphere) or euler (the paper's scheme).
# null picks exact for rmp and rkmk4 for qp. substeps per output sample: null chooses from the
# stiffness Omega sqrt(alpha_z beta_z) and the step.
integrator: null
substeps: null

# rmp only: the tangent-space centre mu, mean (Karcher mean) or first (first sample).
centre: null
# qp only: the goal g, mean (Karcher mean), identity, or a quaternion [w, x, y, z].
goal: null
