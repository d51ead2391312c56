"""The one exception family of loadshare; every message names the field, the value and what is allowed."""

from __future__ import annotations


class LoadshareError(Exception):
    """Base class of every error loadshare raises on purpose."""


class ParameterError(LoadshareError, ValueError):
    """A parameter (or scenario key) has a value outside what is allowed.

    Attributes:
        field: dotted name of the offending key, e.g. ``admittance.mass_ee``.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")

    def with_prefix(self, prefix: str) -> ParameterError:
        """The same error with ``prefix.`` put before the field name."""
        return ParameterError(f"{prefix}.{self.field}", self.value, self.allowed)


class InputError(LoadshareError, ValueError):
    """A runtime input (sensor message, array) is malformed."""
