"""The one exception type for bad user input (room files, specs, configs)."""


class InputError(ValueError):
    """Bad user input: the message is one line naming the file/field, the reason and the fix.

    The CLI prints it to stderr without a traceback and exits with status 2.
    """
