"""Errors that the CLI turns into one-line messages with exit status 2."""


class HarnessError(Exception):
    """Bad input from the user: a file, an option or a system description that cannot work.

    The message is one line that names the offending value and what is allowed.
    """


class ParameterError(HarnessError):
    """A bad argument of a library function: the message names the parameter.

    ``template`` holds ``{name}`` for each parameter in ``parameters`` and ``{key}`` fields for
    the ``values``. ``str()`` names the parameters as they are (``seed``); the CLI names its
    options instead with :meth:`message` (``--seed``), so each layer speaks its own words.
    """

    def __init__(self, template: str, *parameters: str, **values: object) -> None:
        self.template = template
        self.parameters = parameters
        self.values = values
        super().__init__(self.message())

    def message(self, names: dict[str, str] | None = None) -> str:
        """The message with each parameter named as in ``names`` (default: its own name)."""
        names = names or {}
        return self.template.format(**{p: names.get(p, p) for p in self.parameters}, **self.values)
