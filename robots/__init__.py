"""Shipped robot descriptions (URDF), primitive geometry with real dimensions."""
