"""The scene-file reference (docs/scene_reference.md) is generated from the schema and must be current."""

from __future__ import annotations

from pathlib import Path

from handdyn.scene import reference_markdown, schema

DOC = Path(__file__).resolve().parents[2] / "docs" / "scene_reference.md"


def test_reference_is_current() -> None:
    assert DOC.read_text(encoding="utf-8") == reference_markdown(), (
        "docs/scene_reference.md is stale: regenerate it with "
        "python -c 'import handdyn.scene as s; open(\"docs/scene_reference.md\", \"w\").write(s.reference_markdown())'"
    )


def test_reference_names_every_field_with_units() -> None:
    text = reference_markdown()
    for model in schema()["$defs"].values():
        for field in model.get("properties", {}):
            assert f"`{field}`" in text
    assert "| `mass` |" in text and "(kg)" in text and "(m)" in text
