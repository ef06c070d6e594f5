"""The error the user's input causes, told apart from the library's own faults.

``InputError`` (a ``ValueError``) is raised for a bad value, file, path or option the
user gave; the message names it and what is allowed. The command line exits 2 for it
and 3, with the traceback, for any other exception: a ``ValueError`` raised anywhere
else is a bug of wormfield's, not the user's mistake. ``config.ConfigError`` is one.
"""


class InputError(ValueError):
    """Bad input: the message names the key, path or value and what is allowed."""
