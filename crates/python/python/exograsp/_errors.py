"""Exceptions of exograsp. Every error the package raises derives from :class:`Error`."""


class Error(Exception):
    """Base of every exograsp error (a damaged recording, a camera that stopped, ...)."""


class InvalidInputError(Error, ValueError):
    """An argument, array, file or parameter that is not what was expected."""


class NotFoundError(Error, FileNotFoundError):
    """A file or folder that does not exist."""
