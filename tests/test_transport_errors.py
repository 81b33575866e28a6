"""Damaged transition files raise TransportError naming the file, never return wrong data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import adp.transport.schema as schema
import adp.transport.writer as writer
from adp.errors import TransportError
from adp.transport import read_episode, read_info, verify_file
from adp.transport.synthetic import synthetic_episode, write_synthetic


@pytest.fixture(scope="module")
def original(tmp_path_factory) -> tuple[bytes, dict[str, np.ndarray]]:
    path = tmp_path_factory.mktemp("orig") / "ep-0.mcap"
    ep = synthetic_episode(np.random.default_rng(9), n=12, act_dim=4)
    write_synthetic(path, ep, foxglove=True)
    return path.read_bytes(), {k: np.array(v) for k, v in read_episode(path).arrays.items()}


def _damaged(tmp_path: Path, data: bytes) -> Path:
    path = tmp_path / "ep-bad.mcap"
    path.write_bytes(data)
    return path


def test_truncated_files_raise(tmp_path, original):
    data, _ = original
    size = len(data)
    for cut in (0, 4, 8, 40, size // 3, size // 2, size - 100, size - 29, size - 9, size - 1):
        path = _damaged(tmp_path, data[:cut])
        for fn in (read_episode, read_info, verify_file):
            with pytest.raises(TransportError, match="ep-bad.mcap"):
                fn(path)


def test_flipped_bytes_never_pass_silently(tmp_path, original):
    data, arrays = original
    positions = sorted(set(np.linspace(0, len(data) - 1, 90).astype(int).tolist()))
    caught_by_read = 0
    for pos in positions:
        bad = bytearray(data)
        bad[pos] ^= 0x5A
        path = _damaged(tmp_path, bytes(bad))
        with pytest.raises(TransportError, match="ep-bad.mcap"):
            verify_file(path)
        try:
            got = read_episode(path).arrays
        except TransportError:
            caught_by_read += 1
            continue
        # The flip landed in a part the learner does not read (a Foxglove chunk): the data
        # it returns must still be exactly the original.
        for key, value in arrays.items():
            np.testing.assert_array_equal(got[key], value, err_msg=f"flip at {pos}: {key}")
    assert caught_by_read > len(positions) // 4


def test_future_schema_version_is_refused(tmp_path, monkeypatch):
    ep = synthetic_episode(np.random.default_rng(1), n=5)
    path = tmp_path / "ep-0.mcap"
    monkeypatch.setattr(schema, "SCHEMA_VERSION", 2)
    monkeypatch.setattr(writer, "SCHEMA_VERSION", 2)
    write_synthetic(path, ep, foxglove=False)
    monkeypatch.undo()
    for fn in (read_episode, read_info):
        with pytest.raises(TransportError, match=r"ep-0.mcap.*version '?2'?.*supports version 1"):
            fn(path)


def test_block_with_future_version_is_refused():
    dims = schema.Dims(1, 2, 1, 0, 0)
    cols = {f.name: np.zeros(dims.shape(f), f.dtype) for f in schema.FIELDS}
    block = bytearray(schema.encode_block(dims, cols))
    assert schema.decode_block(bytes(block), "x")[0] == dims
    block[4] = 3
    with pytest.raises(TransportError, match="block-src.*version 3"):
        schema.decode_block(bytes(block), "block-src")
    block[4] = schema.SCHEMA_VERSION
    with pytest.raises(TransportError, match="block-src.*implies"):
        schema.decode_block(bytes(block[:-8]), "block-src")


def test_not_an_mcap_file(tmp_path):
    path = _damaged(tmp_path, b"pickle? no." * 50)
    with pytest.raises(TransportError, match="ep-bad.mcap.*magic"):
        read_episode(path)
