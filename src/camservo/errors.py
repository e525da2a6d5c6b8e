"""User-facing errors: one line that names the thing and the problem, never a traceback."""


class CamservoError(Exception):
    """An error caused by the user's input or environment, shown as one line by the CLI."""
