"""The scene error: one line naming the file, the field path, what was expected and what was given."""

from __future__ import annotations

from ..errors import InputError

__all__ = ["SceneError"]


class SceneError(InputError):
    """A scene file that cannot be loaded: ``str(err)`` is ``FILE: FIELD: expected ..., got ...`` on one line.

    Attributes
    ----------
    file : str
    field : str
        The field path (``contacts[2].mu``), or ``""`` for the file as a whole.
    expected, got : str
    """

    def __init__(self, file: str, field: str, expected: str, got: str = "") -> None:
        self.file, self.field, self.expected, self.got = str(file), field, expected, got
        where = f"{self.file}: {field}: " if field else f"{self.file}: "
        text = f"{where}expected {expected}" + (f", got {got}" if got else "")
        super().__init__(" ".join(text.split()))
