"""Integrators and the monolithic solver."""
