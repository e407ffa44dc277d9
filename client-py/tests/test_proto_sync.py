"""The committed stubs are exactly what the pinned grpcio-tools makes of proto/."""
from __future__ import annotations

import importlib.util
import pathlib

CLIENT = pathlib.Path(__file__).resolve().parents[1]
COMMITTED = CLIENT / "src" / "pmtg_client" / "_proto"


def load_generator():
    spec = importlib.util.spec_from_file_location("gen_proto", CLIENT / "scripts" / "gen_proto.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stubs_match_proto(tmp_path):
    written = load_generator().generate(tmp_path)
    fresh = {p.relative_to(tmp_path) for p in written}
    committed = {p.relative_to(COMMITTED) for p in COMMITTED.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert fresh == committed, "stub file set differs: run python client-py/scripts/gen_proto.py"
    for rel in sorted(fresh):
        assert (tmp_path / rel).read_bytes() == (COMMITTED / rel).read_bytes(), (
            f"{rel} drifted from proto/: run python client-py/scripts/gen_proto.py")
    assert any(p.suffix == ".pyi" for p in fresh)
