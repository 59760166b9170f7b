"""Shipped task configurations (YAML)."""
