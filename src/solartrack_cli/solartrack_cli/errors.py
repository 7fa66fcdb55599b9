"""Errors of the solartrack commands: one root, subclasses that also derive from the builtin."""


class ToolsError(Exception):
    """Root of every error the solartrack commands raise for bad input or a failed run."""


class ScenarioError(ToolsError, ValueError):
    """A scenario field is invalid; the message names the field and the value."""


class EngineError(ToolsError, RuntimeError):
    """The closed loop could not continue (for example the plant integration failed)."""


class ReportError(ToolsError, ValueError):
    """A report input is unusable; the message names the bag or topic."""


class ArgumentError(ToolsError, ValueError):
    """A bad command-line argument; the umbrella prints it on one line and exits 2."""

    def __init__(self, option, message):
        super().__init__(f'argument {option}: {message}')
