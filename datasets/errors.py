"""The one exception type for bad user input (room files, specs, configs), and one-line warnings."""


class InputError(ValueError):
    """Bad user input: the message is one line naming the file/field, the reason and the fix.

    The CLI prints it to stderr without a traceback and exits with status 2.
    """


def warn(message: str) -> None:
    """Print one warning line to stderr (``gslbench: warning: ...``); the work goes on."""
    import sys

    print(f"gslbench: warning: {message}", file=sys.stderr, flush=True)
