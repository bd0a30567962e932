"""Error types. Every error a user can cause derives from :class:`TeleopSimError`.

The CLI maps :class:`TeleopSimError` to exit code 2 with its message (no traceback); anything
else is a bug and is allowed to show its traceback.
"""

from __future__ import annotations


class TeleopSimError(Exception):
    """Base of all user-facing errors (bad scenario, bad model name, bad CLI usage)."""


class ScenarioError(TeleopSimError, ValueError):
    """A scenario file or override is malformed.

    The message names the file, the dotted key, what was found and what was expected.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None) -> None:
        self.file = file
        self.key = key
        where = ""
        if file:
            where += f"{file}: "
        if key:
            where += f"key '{key}': "
        super().__init__(where + message)


class ModelError(TeleopSimError):
    """An arm, environment or model parameter is unknown or invalid."""


class ConfigError(TeleopSimError, ValueError):
    """Invalid parameters passed to a library object (channel, operator, controller, analysis)."""
