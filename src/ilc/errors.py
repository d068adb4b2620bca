"""Exception types raised at ilc's boundaries.

Every error a user can cause (a bad file, a bad mesh, a bad argument) is an
:class:`IlcError`; the CLI prints its message on one line and exits with code 2.
"""


class IlcError(Exception):
    """Base class of every error ilc raises on purpose."""


class ShapeFileError(IlcError):
    """A mesh file is missing, unreadable, or in an unsupported format."""


class InvalidShapeError(IlcError):
    """A mesh was read but cannot be used (NaN coordinates, non-manifold, ...)."""


class InvalidArgumentError(IlcError, ValueError):
    """An argument is out of range or inconsistent with the shape."""
