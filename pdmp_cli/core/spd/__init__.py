"""SPD matrices: the affine-invariant geometry of stiffness and damping profiles."""
