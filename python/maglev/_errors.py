"""Exceptions of the maglev package.

A bad scenario key or value raises ConfigError (a ValueError) whose text is the CLI's message,
``FILE:LINE: key 'KEY': MESSAGE`` with the location parts left out where they do not apply; an
unknown key raises UnknownKeyError, which is also a KeyError.
"""


class ConfigError(ValueError):
    """A bad scenario input, with the parts of the C++ ConfigError.

    Attributes: ``file`` (scenario file, "--set" for overrides, "" for values set from Python),
    ``line`` (1-based, 0 when not applicable), ``key`` (dotted key, "" when not applicable) and
    ``message`` (the text without the location prefix). ``str(e)`` is the full text.
    """

    def __init__(self, what, file="", line=0, key="", message=None):
        super().__init__(what)
        self.file = file
        self.line = line
        self.key = key
        self.message = what if message is None else message

    def __str__(self):
        return str(self.args[0]) if self.args else ""


class UnknownKeyError(ConfigError, KeyError):
    """An unknown scenario key (the message suggests the closest keys)."""

    __str__ = ConfigError.__str__


class UnknownUnitError(KeyError):
    """A controller given for a control unit that the plant does not have."""

    def __str__(self):
        return str(self.args[0]) if self.args else ""
