"""Spectral tools: Laplace-Beltrami eigenbases, descriptors, functional maps."""

from .basis import laplacian_eigenbasis

__all__ = ["laplacian_eigenbasis"]
