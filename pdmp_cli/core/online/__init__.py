"""Online use of a model: following a live rhythm, and learning one row by row."""
