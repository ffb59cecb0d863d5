"""``ablate``: the Table 2 trees and every peer in trees/peers/, on the same episodes, at one commit."""

from __future__ import annotations

import json

import pytest

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.trials import ablate, report
from consistnav_bt.trials.commit import code_commit
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler

SUITE = """version: 1
name: synth
scenes: {generator: apartment, seeds: [1, 2]}
episodes_per_scene: 3
protocol: {max_steps: 30}
"""

PEER = "version: 1\nname: {name}\nroot: Running\n"


@pytest.fixture
def home(tmp_path):
    """A --home whose trees/peers/ holds one temporary peer tree, ``mypeer.yaml``."""
    peers = tmp_path / "home" / "trees" / "peers"
    peers.mkdir(parents=True)
    (peers / "mypeer.yaml").write_text(PEER.format(name="mypeer"))
    paths.set_home(tmp_path / "home")
    yield peers
    paths.set_home(None)


def test_every_tree_in_trees_peers_is_a_peer_after_the_four_ablation_trees(home):
    variants = ablate.ablation_variants()
    assert [v.key for v in variants[:4]] == [v.key for v in report.ABLATION]
    peers = [v for v in variants if v.is_peer]
    assert "mypeer" in [v.key for v in peers] and variants[-len(peers):] == peers
    mine = next(v for v in peers if v.key == "mypeer")
    assert mine.label == "Peer: mypeer" and (mine.pcm, mine.fsec, mine.saac) == (None, None, None)
    assert ablate.tree_file(mine) == home / "mypeer.yaml"


def test_a_peer_named_like_an_ablation_variant_is_refused(home):
    (home / "pcm.yaml").write_text(PEER.format(name="pcm"))
    with pytest.raises(InputError) as info:
        ablate.peer_variants()
    assert str(info.value) == (f"{home / 'pcm.yaml'}: error[bad-tree]: a peer tree may not be "
                               f"named like an ablation variant (pcm): both would run into "
                               f"DIR/pcm/; rename the file")


def test_ablate_runs_the_peers_at_one_commit_and_stamps_it(home, tmp_path):
    (tmp_path / "s.yaml").write_text(SUITE)
    out = tmp_path / "abl"
    kw = dict(episode_fn=synthetic_episode, sampler=synthetic_sampler, progress=False)
    result = ablate.run_ablation(tmp_path / "s.yaml", out, resume=True, **kw)   # --resume on a
    # fresh folder starts it: the one command to paste for every sitting
    keys = [v.key for v in ablate.ablation_variants()]
    here = code_commit()
    for key in keys:
        run = json.loads((out / key / "run.json").read_text())
        assert run["commit"] == here and len((out / key / "episodes.jsonl").read_text().splitlines()) == 6
    md = (out / "table2.md").read_text()
    assert md == result["markdown"] and f"Every run made at commit `{here}`." in md
    assert "| Peer: mypeer | - | - | - |" in md
    data = json.loads((out / "table2.json").read_text())
    assert data["commit"] == here and [r["key"] for r in data["rows"]] == keys
    pairs = [(p["a"], p["b"]) for p in data["paired"]]
    assert ("non_executive", "mypeer") in pairs and ("mypeer", "consistnav") in pairs
    assert all(len(p["sr_ci"]) == 2 and len(p["spl_ci"]) == 2 for p in data["paired"])

    # a run in the folder made at another commit (other code): refused before anything runs
    run_file = out / "pcm" / "run.json"
    run_file.write_text(json.dumps({**json.loads(run_file.read_text()), "commit": "f" * 40,
                                    "code": "f" * 16}))
    before = {k: (out / k / "episodes.jsonl").read_bytes() for k in keys}
    (out / "non_executive" / "episodes.jsonl").write_bytes(b"")    # would be re-run if it ran
    with pytest.raises(InputError) as info:
        ablate.run_ablation(tmp_path / "s.yaml", out, resume=True, **kw)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{run_file}: error[mixed-commits]: {out / 'pcm'} was "
                                              f"made at commit ffffffffffff, this checkout is at ")
    assert "git checkout ffffffffffff and run ablate --resume there" in msg
    assert (out / "non_executive" / "episodes.jsonl").read_bytes() == b""
    assert all((out / k / "episodes.jsonl").read_bytes() == before[k] for k in keys[1:])
