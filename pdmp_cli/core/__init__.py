"""Numerical core of pdmp: quaternion maps, periodic basis, DMPs. No files, no terminal.

Sub-packages by subject: :mod:`.rotations` (quaternion maps), :mod:`.rhythm` (periods, phases,
segments), :mod:`.dmp` (the periodic DMP, fitting, settling, rollouts), :mod:`.methods` (the
method table and RMP-DMP, QP-DMP, SPD-DMP), :mod:`.online` (following and learning a live
rhythm); beside them the shared pieces: errors, the option schemas, validation, the compiled
kernels' loader, statistics and the trajectory container.

Notation (Abu-Dakka, Saveriano, Peternel, "Periodic DMP formulation for Quaternion Trajectories";
equation numbers of that paper, corrected as in docs/equations.md):

=========  ===================================================================  ==========
symbol     meaning                                                              paper
=========  ===================================================================  ==========
phi        phase, ``phi = Omega t`` (rad)                                       eq. 3
Omega      angular frequency ``2 pi / period`` (rad/s)                          eq. 1-2
alpha_z    damping gain (default 48)                                            eq. 1
beta_z     stiffness gain (default ``alpha_z / 4``)                             eq. 1
psi_i      von Mises kernel ``exp(h (cos(phi - c_i) - 1))``, ``c_i = 2 pi i/N``  eq. 5
w_i        kernel weights, shape (N, 3)                                         eq. 4, 13
r, A_r     amplitude modulation (scalar per axis / diagonal)                    eq. 4, 13
mu         tangent-space centre (RMP-DMP), Karcher mean by default              §IV-A
g          goal orientation (QP-DMP), Karcher mean by default                   eq. 11
eta        QP-DMP velocity state, ``omega = Omega eta`` (world frame)           eq. 11-12
zeta       tangent coordinates ``Log(q * conj(mu))`` (R^3)                      eq. 7
=========  ===================================================================  ==========

Quaternions are ``[w, x, y, z]``, Hamilton product; angles in radians; times in seconds.
"""
