"""Rhythm: periods, phases, steady segments and cycle matching of periodic signals."""
