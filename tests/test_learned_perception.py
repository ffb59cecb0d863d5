"""The learned detector: training lowers the loss, the shipped weights meet their card, bad
weights and bad inputs are one line, and a suite selects it (docs/perception.md).

Everything here is deterministic (seeded frames, seeded training on fixed threads, the
model card's fixed check set), and small: a handful of rendered frames, a few dozen steps.
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from consistnav_bt.cli import main  # noqa: E402
from consistnav_bt.sim.dataset import labels, training_frames  # noqa: E402
from consistnav_bt.sim.generator import generate  # noqa: E402
from consistnav_bt.stack.perception.learned import dataset as ds  # noqa: E402
from consistnav_bt.stack.perception.learned import weights as wts  # noqa: E402
from consistnav_bt.stack.perception.learned.train import (TrainConfig, deterministic,  # noqa: E402
                                                          train_detector, train_verifier)

ONE_LINE = re.compile(r"^\S+: error\[[a-z-]+\]: .+$")


@pytest.fixture(scope="module")
def tiny_set():
    """Eight rendered training frames of one training apartment, as a TrainingSet."""
    frames = list(training_frames(generate(5001), 8, seed=0, variants=2))
    cats, boxes = [], []
    for k, f in enumerate(frames):
        cat, b = labels(f.seg, f.instances)
        cats.append(cat)
        boxes.append(np.concatenate([np.full((len(b), 1), k, np.int32), b], axis=1))
    return ds.TrainingSet(np.stack([f.rgb for f in frames]), np.stack(cats), np.concatenate(boxes),
                          np.zeros(len(frames), np.int32), {})


def _quick(steps: int, seed: int = 0) -> TrainConfig:
    return TrainConfig(seed=seed, threads=1, detector_steps=steps, detector_batch=4, detector_lr=3e-3,
                       verifier_steps=steps, verifier_batch=16, verifier_lr=3e-3)


def test_labels_are_the_segmentations_categories_and_boxes():
    seg = np.full((6, 8), -1, np.int32)
    seg[1:3, 2:5] = 4
    seg[4:6, 0:2] = 7
    cat, boxes = labels(seg, {4: "sofa", 7: "plant", 9: "bed"})
    assert cat[1, 2] == ds_index("sofa") and cat[5, 1] == ds_index("plant") and cat[0, 0] == 0
    assert boxes.tolist() == [[4, ds_index("sofa"), 2, 1, 5, 3, 6], [7, ds_index("plant"), 0, 4, 2, 6, 4]]


def ds_index(cat: str) -> int:
    from consistnav_bt.sim.dataset import CATEGORY_INDEX

    return CATEGORY_INDEX[cat]


def test_a_few_training_steps_lower_both_losses(tiny_set):
    cfg = _quick(30)
    deterministic(cfg.seed, cfg.threads)
    x, y = ds.detector_arrays(tiny_set)
    _, det = train_detector(x, y, cfg)
    _, ver = train_verifier(tiny_set, cfg)
    assert np.mean(det[-5:]) < 0.7 * np.mean(det[:5])
    assert np.mean(ver[-5:]) < 0.8 * np.mean(ver[:5])


def test_training_is_reproducible(tiny_set):
    x, y = ds.detector_arrays(tiny_set)

    def run(seed):
        cfg = _quick(4, seed)
        deterministic(cfg.seed, cfg.threads)
        net, losses = train_detector(x, y, cfg)
        return losses, next(iter(net.state_dict().values())).clone()

    (a, wa), (b, wb), (c, _) = run(0), run(0), run(1)
    assert a == b and torch.equal(wa, wb)
    assert a != c


def test_the_shipped_weights_reach_the_card_on_the_check_set():
    """The card's ``check`` metrics were computed on the same fixed, unseen frames; inference
    is deterministic, so only a different CPU's float rounding can move them (tolerance)."""
    from consistnav_bt.trials.perception_eval import CHECK_MAX_FRAMES, check_episodes, evaluate

    card = wts.check_weights()
    check = card["check"]
    report = evaluate(check_episodes(), "learned", max_frames=CHECK_MAX_FRAMES)
    assert report["frames"] == check["frames"]
    assert report["mAP50"] == pytest.approx(check["mAP50"], abs=0.02)
    assert report["mAP50"] >= 0.5
    for cat, ap in check["ap50"].items():
        assert report["categories"][cat]["ap50"] == pytest.approx(ap, abs=0.05), cat
    assert report["verifier"]["auc"] == pytest.approx(check["verifier_auc"], abs=0.02)


@pytest.fixture
def weights_copy(tmp_path):
    dst = tmp_path / "weights"
    shutil.copytree(wts.SHIPPED, dst)
    return dst


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ONE_LINE.match(err[0]) and "Traceback" not in err[0], err
    return err[0]


def test_a_corrupt_weights_file_is_one_line_and_exit_1(weights_copy, capsys):
    data = bytearray((weights_copy / "detector.pt").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (weights_copy / "detector.pt").write_bytes(bytes(data))
    line = _one_line_error(capsys, ["perception", "eval", "--suite", "smoke", "--episodes", "1",
                                    "--weights", str(weights_copy)])
    assert line.startswith(f"{weights_copy / 'detector.pt'}: error[bad-weights]: sha256 mismatch")


def test_a_missing_weights_file_or_card_is_one_line_and_exit_1(weights_copy, capsys):
    (weights_copy / "verifier.pt").unlink()
    line = _one_line_error(capsys, ["perception", "eval", "--suite", "smoke", "--weights", str(weights_copy)])
    assert "verifier.pt: error[bad-weights]: the verifier weights file is missing" in line
    (weights_copy / "card.json").unlink()
    line = _one_line_error(capsys, ["perception", "eval", "--suite", "smoke", "--weights", str(weights_copy)])
    assert "card.json: error[bad-weights]: no model card here" in line


def test_a_suite_with_the_learned_detector_checks_the_shipped_weights(weights_copy, monkeypatch):
    from consistnav_bt.trials.suite import SuiteError, suite_from_text

    text = ("version: 1\nname: s\nscenes: {generator: apartment, seeds: [1]}\n"
            "episodes_per_scene: 1\nperception: {detector: learned}\n")
    assert suite_from_text(text, "s.yaml").perception == {"detector": "learned"}
    (weights_copy / "verifier.pt").write_bytes(b"not weights")
    monkeypatch.setattr(wts, "SHIPPED", weights_copy)
    with pytest.raises(SuiteError) as err:
        suite_from_text(text, "s.yaml")
    assert str(err.value).startswith("s.yaml:5:24: error[bad-suite]: perception.detector: learned: ")
    assert "sha256 mismatch" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("argv, code", [
    (["perception", "dataset", "--suite", "no_such_suite", "--out", "{tmp}/d"], "bad-suite"),
    (["perception", "dataset", "--suite", "smoke", "--out", "{tmp}/file"], "bad-out"),
    (["perception", "train", "--data", "{tmp}", "--out", "{tmp}/w"], "bad-data"),
    (["perception", "eval", "--suite", "no_such_suite"], "bad-suite"),
])
def test_perception_commands_bad_inputs_are_one_line(tmp_path, capsys, argv, code):
    (tmp_path / "file").write_text("x")
    line = _one_line_error(capsys, [a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert f"error[{code}]" in line


def test_a_bad_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["perception", "eval", "--suite", "smoke", "--detector", "yolo"])
    assert exc.value.code == 2


def test_the_stack_runs_the_learned_detector_when_the_suite_says_so():
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.stack.navigation import NavigationStack
    from consistnav_bt.stack.perception.learned.detector import ITM_HIGH, ITM_LOW, LearnedDetector
    from consistnav_bt.task import CATEGORIES

    spec = generate(9001)
    with PyBulletWorld(spec) as world:
        stack = NavigationStack.for_world(world, noise={"detector": "learned"}, seed=0)
        assert isinstance(stack.detector, LearnedDetector)
        assert torch.get_num_threads() == 1
        found = []
        obs = world.reset()
        for _ in range(12):
            dets = stack.perceive(obs, "bed")
            stack.update_maps(obs, dets, "bed")
            found += dets
            obs = world.step("LEFT")
    assert found, "a full turn in an apartment sees something"
    for d in found:
        assert d.category in CATEGORIES and 0 < d.score <= 1 and ITM_LOW <= d.itm <= ITM_HIGH
        x0, y0, x1, y1 = d.box
        assert d.mask.shape == (y1 - y0, x1 - x0) and d.mask.any() and d.instance_id == -1
    assert any(d.position is not None for d in found)
    assert stack.stats["detector_errors"] == 0


def test_the_model_card_quotes_the_card_json():
    """MODEL_CARD.md (for people) and card.json (for the loader) say the same: the hashes,
    the frame count, the check-set and val figures."""
    card = wts.read_card()
    text = (wts.SHIPPED / "MODEL_CARD.md").read_text()
    for kind in ("detector", "verifier"):
        assert card["files"][kind]["sha256"] in text, kind
    assert f"{card['data']['frames']:,} frames" in text
    assert f"mAP50 {card['check']['mAP50']:.3f}" in text
    assert f"mAP50 {card['metrics']['val']['mAP50']:.3f}" in text
