"""Caches keyed on source fingerprints: any edit to the code invalidates them."""

from __future__ import annotations

from pathlib import Path

from sar_common.fingerprint import source_fingerprint


def test_fingerprint_changes_with_any_byte_and_ignores_order(tmp_path: Path) -> None:
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    before = source_fingerprint([a, b])
    assert source_fingerprint([b, a]) == before
    b.write_text("y = 3\n")
    assert source_fingerprint([a, b]) != before


def test_map_cache_key_covers_the_radio_model_source() -> None:
    """Regression: a hand-bumped MODEL_VERSION once stayed put while the physics changed."""
    import rf_world.radio as radio
    from rf_world.radio.scene import _model_fingerprint

    assert radio.MODEL_VERSION.endswith(_model_fingerprint())
    here = Path(radio.__file__).parent
    assert _model_fingerprint() == source_fingerprint(
        [*here.glob("*.py"), here.parent / "maps.py", here.parent / "geometry.py"])
    assert len(list(here.glob("*.py"))) >= 5
