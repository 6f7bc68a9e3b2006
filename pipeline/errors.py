"""One exception hierarchy for the package.

`HlpError` and its subclasses carry a one-line message fit to show a user; the CLI prints it
and exits non-zero. Faults inside one trial are not exceptions: they become a quarantine
reason (see `pipeline.ingest.faults`).
"""


class HlpError(Exception):
    """Base class: a user-facing error with a one-line message."""


class SourceError(HlpError):
    """The dataset source cannot be used (missing path, not a zip, no dataset inside)."""


class ParamsError(HlpError):
    """params.yaml (or a CLI override) has an unknown key or an invalid value."""


class SchemaError(HlpError):
    """A table does not match its declared schema; the message lists every problem."""


class OutputError(HlpError):
    """An output folder cannot be used: it holds other data, an input, or is not writable."""


class InputError(HlpError):
    """An input file or folder cannot be used: missing, of the wrong kind, or not what it
    claims to be."""
