# Shaking / mixing: a fast back-and-forth rotation with sharp turns, recorded over several cycles
# (the paper's Fig. 6). QP-DMP with more kernels; the period is the sample's 0.8 s (leave it out
# and pdmp estimates it from the recording).
method: qp
period: 0.8
n_basis: 80
goal: mean
