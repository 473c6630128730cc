"""Rotations: unit quaternions ([w, x, y, z]) and their maps, on arrays and on plain floats."""
