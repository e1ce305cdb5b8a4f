"""The one exception type the CLI turns into a one-line error."""


class EgrctlError(Exception):
    """A user-facing error: bad input, a bad file, an impossible request."""
