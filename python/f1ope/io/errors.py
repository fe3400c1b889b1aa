"""Errors of the import/export pipeline: every one carries a documented id (docs/errors.md)."""


class IoFormatError(Exception):
    """A bad input (bag, zarr archive, config, dataset) or an output that cannot be written.

    ``id`` is the stable error id (``io.E12xx``); the message names the file and the field, the
    topic and the time where that applies.
    """

    def __init__(self, error_id: str, message: str):
        super().__init__(f"[f1ope.{error_id}] {message}")
        self.id = error_id
        self.detail = message


class ConfigFormatError(IoFormatError):
    """A bad configuration or option value (exit status 2, like f1ope_cli's ConfigError)."""


def fail(error_id: str, message: str):
    raise IoFormatError(error_id, message)


def fail_config(error_id: str, message: str):
    raise ConfigFormatError(error_id, message)
