"""Periodic DMPs: the basis, the linear DMP, regression, fitting, settling and rollouts."""
