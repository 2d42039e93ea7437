"""Errors a user can cause: bad parameters, bad files, bad scenarios."""


class UsageError(ValueError):
    """A parameter, file or scenario value is impossible; the message names it and the range.

    The command line turns it into exit code 2 and one line on stderr.
    """
