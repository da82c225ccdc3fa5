"""Errors that the CLI turns into one-line messages with exit status 2."""


class HarnessError(Exception):
    """Bad input from the user: a file, an option or a system description that cannot work.

    The message is one line that names the offending value and what is allowed.
    """
