"""The ``figures:`` block: the file formats every figure is written in.

``figures: {format: [png, pdf, svg]}`` (the command line's ``--format png,pdf,svg`` sets the
same key). A PNG is always written, for ``rfggd report`` and the terminal's previews; each
other format listed is the same figure saved once more, as vector graphics, next to it
(``trajectory.pdf`` beside ``trajectory.png``). Animations stay GIFs.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from rfggd_cli.config.base import ConfigModel

FORMATS = ("png", "pdf", "svg")
Format = Literal["png", "pdf", "svg"]


class FiguresConfig(ConfigModel):
    """``figures:`` (module docstring)."""

    format: Annotated[list[Format], Field(min_length=1, max_length=len(FORMATS))] = Field(
        default_factory=lambda: ["png"]
    )

    @field_validator("format")
    @classmethod
    def _once_each(cls, value: list[str]) -> list[str]:
        twice = sorted({name for name in value if value.count(name) > 1})
        if twice:
            raise ValueError(f"lists {', '.join(twice)} more than once")
        return value


def parse_formats(text: str) -> list[str]:
    """``--format png,pdf`` as a list; ValueError naming an unknown format."""
    names = [part.strip().lower() for part in text.split(",") if part.strip()]
    unknown = [name for name in names if name not in FORMATS]
    if not names or unknown:
        raise ValueError(
            f"expected formats from {', '.join(FORMATS)} separated by commas, got {text!r}"
        )
    return list(dict.fromkeys(names))


__all__ = ["FORMATS", "FiguresConfig", "parse_formats"]
