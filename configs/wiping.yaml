# Wiping / polishing: a smooth, slow tilt cycle recorded as one closed cycle (the paper's Fig. 7).
# RMP-DMP around the mean orientation; the default kernels resolve it.
method: rmp
alpha_z: 48.0
n_basis: 50
centre: mean
