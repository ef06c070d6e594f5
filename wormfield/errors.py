"""The error the user's input causes, told apart from the library's own faults.

``InputError`` (a ``ValueError``) is raised for a bad value, file, path or option the
user gave; the message names it and what is allowed. The command line exits 2 for it
and 3, with the traceback, for any other exception: a ``ValueError`` raised anywhere
else is a bug of wormfield's, not the user's mistake. ``ConfigError`` is one: a config's
key or value, named as a config file names it (``section.key``), whether it came from a
file, a ``--set`` or a parameter section built in Python (``BodyParams(strands=5)``).
"""


class InputError(ValueError):
    """Bad input: the message names the key, path or value and what is allowed."""


class ConfigError(InputError):
    """A bad key or value; the message names it (``section.key``) and what is allowed."""
