"""``scara_paper``: the JSON shape, the text tables and the written report."""

from __future__ import annotations

import json

import pytest

from scara_ros import paper
from scara_ros.core.physics.integrators import STEPPERS

pytestmark = pytest.mark.core

METHODS = {"rkam", "rkgm1", "rkgm2", "rk4", "euler"}
ROW_KEYS = {"t", "closed_form", "numeric", "error"}


def test_json_output_has_the_stated_shape(capsys: pytest.CaptureFixture[str]) -> None:
    assert paper.main(["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"h", "tables", "orders"}
    assert data["h"] == 0.25
    assert set(data["tables"]) == set(data["orders"]) == METHODS == set(STEPPERS)
    for method in METHODS:
        assert set(data["tables"][method]) == {"e1", "e2", "e3", "e4"}
        for rows in data["tables"][method].values():
            assert [row["t"] for row in rows] == [0.0, 0.25, 0.5, 0.75, 1.0]
            for row in rows:
                assert set(row) == ROW_KEYS
                assert row["error"] == pytest.approx(row["numeric"] - row["closed_form"])
        orders = data["orders"][method]
        assert set(orders) == {"linear", "nonlinear"}
        assert all(isinstance(p, float) for p in orders.values())


def test_text_output_has_every_table_and_the_orders(capsys: pytest.CaptureFixture[str]) -> None:
    assert paper.main([]) == 0
    out = capsys.readouterr().out
    for method in METHODS:
        for name in ("e1", "e2", "e3", "e4"):
            assert f"{method}: {name}(t), h = 0.25 s" in out
    assert "measured order" in out
    assert 'printed "exact" vs our closed form' in out


def test_out_writes_the_report_and_the_plot(tmp_path, capsys) -> None:
    pytest.importorskip("matplotlib")
    assert paper.main(["--json", "--out", str(tmp_path / "report")]) == 0
    capsys.readouterr()
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Column by column" in text and "## Measured orders" in text
    assert text.count("DISAGREE") >= 1  # the printed tables do not all match the closed form
    assert (tmp_path / "report" / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_printed_error_conventions_are_read_row_by_row() -> None:
    labels = paper.error_conventions("e1")
    assert labels[0] == "0" and len(labels) == 5
