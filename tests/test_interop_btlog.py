"""``consistnav-bt export-log``: tick snapshots as Groot2 logs (BT.CPP's FileLogger2 ``.btlog``).

The reference is behaviortreepy's ``FileLogger`` on the same exported tree, driven through
the same statuses (scripted stubs, tests/btcpp_oracle.py): our file must have the same
layout (header, version, XML length and XML, start time, 9-byte records), the same XML
(but for what behaviortreepy's port-less stubs cannot write, see ``oracle.normalize``) and
the same transitions, uid for uid and status for status; only the timestamps differ.
"""

from __future__ import annotations

import gzip
import os
import struct

import btcpp_oracle as oracle
import pytest

from consistnav_bt.cli import main
from consistnav_bt.debug.recorder import SnapshotRecorder
from consistnav_bt.engine.tree.controls import Placeholder
from consistnav_bt.interop import btlog
from consistnav_bt.interop.btcpp_export import export_tree, tree_nodes
from consistnav_bt.tree import compile_file, load_registry

REGISTRY = load_registry(builtin=False, classes=[Placeholder])

SUB = """version: 1
name: sub
root:
  inverter: {Placeholder: {name: a2, type: Act, status: SUCCESS}}
"""

TREE = """version: 1
name: t
subtrees: {sub: sub.yaml}
root:
  selector:
    memory: true
    children:
      - Placeholder: {name: c1, type: Cond, kind: Condition, status: FAILURE}
      - sequence:
          memory: true
          children:
            - Placeholder: {name: a1, type: Act, sequence: [RUNNING, SUCCESS, SUCCESS, RUNNING, SUCCESS]}
            - subtree: sub
            - sequence:
                memory: false
                children:
                  - Placeholder: {name: c2, type: Cond, status: SUCCESS, kind: Condition}
                  - parallel:
                      policy: success_on_all
                      children:
                        - Placeholder: {name: p1, type: Act, sequence: [RUNNING, SUCCESS]}
                        - Placeholder: {name: p2, type: Act, sequence: [RUNNING, RUNNING, FAILURE]}
                  - retry:
                      num_failures: 2
                      child: {Placeholder: {name: r1, type: Act, sequence: [FAILURE, RUNNING]}}
"""

#: The same with the subtree as a child of the parallel (a SubTree carrying the parallel's flags).
TREE_SUBTREE_IN_PARALLEL = TREE.replace(
    "                        - Placeholder: {name: p1, type: Act, sequence: [RUNNING, SUCCESS]}\n",
    "                        - Placeholder: {name: p1, type: Act, sequence: [RUNNING, SUCCESS]}\n"
    "                        - subtree: sub\n")

TICKS = 10


@pytest.fixture(params=[TREE, TREE_SUBTREE_IN_PARALLEL], ids=["tree", "subtree_in_parallel"])
def recorded(request, tmp_path, monkeypatch):
    """A tree above, ticked and recorded as a snapshot: ``(compiled tree, snapshot path)``."""
    assert request.param.count("subtree: sub") == (1 if request.param is TREE else 2)
    (tmp_path / "sub.yaml").write_text(SUB)
    (tmp_path / "t.yaml").write_text(request.param)
    monkeypatch.chdir(tmp_path)
    ct = compile_file("t.yaml", registry=REGISTRY, check_state_graph=False)
    snap = tmp_path / "ep.snap.jsonl.gz"
    with SnapshotRecorder(snap, ct):
        for _ in range(TICKS):
            ct.tree.tick()
    return compile_file("t.yaml", registry=REGISTRY, check_state_graph=False), snap


def _scripts(ct):
    return {n.name: list(n.p.sequence) + [n.p.status] * (3 * TICKS)
            for n in tree_nodes(ct.root) if isinstance(n, Placeholder)}


def test_our_btlog_equals_bt_cpps_file_logger_for_the_same_tree_and_statuses(recorded):
    oracle.require()
    ct, snap = recorded
    ours_bytes = btlog.export_log(snap, REGISTRY)
    theirs_bytes = oracle.btlog_of(export_tree(ct, REGISTRY).xml(), TICKS, _scripts(ct))
    # the layout, byte for byte where it is not a timestamp
    for data in (ours_bytes, theirs_bytes):
        assert data[:18] == b"BTCPP4-FileLogger2" and data[18] == 1
        (n,) = struct.unpack_from("<i", data, 19)
        assert (len(data) - 19 - 4 - n - 8) % 9 == 0
    ours, theirs = btlog.decode(ours_bytes), btlog.decode(theirs_bytes)
    assert oracle.normalize(ours.xml) == oracle.normalize(theirs.xml)
    assert [t[1:] for t in ours.transitions] == [t[1:] for t in theirs.transitions]
    assert len(ours.transitions) > 100
    times = [t for t, _, _ in ours.transitions]
    assert times == sorted(times) and times[-1] >= (TICKS - 1) * btlog.TICK_US


def test_encode_and_decode_are_inverse():
    data = btlog.encode("<root/>\n", 1_700_000_000_000_000, [(0, 1, 1), (5, 2, 2), (2**40, 65535, 3)])
    log = btlog.decode(data)
    assert (log.xml, log.start_us, log.transitions) == ("<root/>\n", 1_700_000_000_000_000,
                                                        [(0, 1, 1), (5, 2, 2), (2**40, 65535, 3)])
    assert len(data) == 18 + 1 + 4 + 8 + 8 + 3 * 9
    with pytest.raises(ValueError):
        btlog.decode(data[:-1])


def test_export_log_command_writes_a_btlog(recorded, tmp_path):
    _ct, snap = recorded
    out = tmp_path / "ep.btlog"
    assert main(["export-log", str(snap), "-o", str(out), "--tick-ms", "250"]) == 0
    assert out.is_file()
    log = btlog.decode(out.read_bytes())
    assert log.transitions[-1][0] >= (TICKS - 1) * 250_000
    assert log.start_us > 0


def test_export_log_needs_a_btlog_name(recorded, tmp_path, capsys):
    _ct, snap = recorded
    with pytest.raises(SystemExit) as exit_:
        main(["export-log", str(snap), "-o", str(tmp_path / "ep.log")])
    assert exit_.value.code == 2 and "*.btlog" in capsys.readouterr().err


def test_a_damaged_snapshot_still_gives_a_log_of_its_ticks(recorded, tmp_path, capsys):
    _ct, snap = recorded
    raw = gzip.decompress(snap.read_bytes()).split(b"\n")
    cut = tmp_path / "cut.snap.jsonl.gz"
    cut.write_bytes(gzip.compress(b"\n".join(raw[:5]) + b"\n"))   # header and 4 ticks, no end line
    out = tmp_path / "cut.btlog"
    assert main(["export-log", str(cut), "-o", str(out)]) == 0
    assert "warning[snapshot-damaged]" in capsys.readouterr().err
    assert max(t for t, _, _ in btlog.decode(out.read_bytes()).transitions) < 4 * btlog.TICK_US


def test_a_snapshot_whose_tree_does_not_compile_here_is_one_line(recorded, tmp_path, capsys):
    _ct, snap = recorded
    raw = gzip.decompress(snap.read_bytes()).replace(b"type: Act", b"type: Act, bogus: 1", 1)
    bad = tmp_path / "bad.snap.jsonl.gz"
    bad.write_bytes(gzip.compress(raw))
    assert main(["export-log", str(bad), "-o", str(tmp_path / "bad.btlog")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{bad}:1: error[snapshot-tree]")
    assert not (tmp_path / "bad.btlog").exists()


def test_not_a_snapshot_is_one_line(tmp_path, capsys):
    junk = tmp_path / "x.snap.jsonl.gz"
    junk.write_bytes(b"nope")
    assert main(["export-log", str(junk), "-o", str(tmp_path / "x.btlog")]) == 1
    assert capsys.readouterr().err.count("\n") == 1
    assert not os.path.exists(tmp_path / "x.btlog")
