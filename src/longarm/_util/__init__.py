"""Shared helpers of every layer: atomic writes of files and whole output folders, progress
lines, input checks at the boundary (shapes, finite values, rotations)."""
