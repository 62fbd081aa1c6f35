"""The one base of every error that is a mistake in the user's input: the commands turn a
YadecalError into one line and exit status 2, whichever layer raised it."""


class YadecalError(Exception):
    """A mistake in what the user gave (a config, a file, an option, a queue's settings)."""
