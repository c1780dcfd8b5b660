"""A style named alone (``stylize(run, content, "old")``, ``--style-label old``) instead of a reference clip."""

import numpy as np
import pytest

from jaxstyle import bvh, inference, transfer
from jaxstyle.cli import main
from jaxstyle.training.run_files import RunError


@pytest.fixture
def punch(xia_dir):
    return transfer.load_clip(xia_dir / "neutral_18_000.bvh")


def test_a_named_style_is_the_runs_learned_code_for_that_label(pretrained, punch):
    assert pretrained.codes_per_style
    table = np.asarray(pretrained.params["stylizer"]["style_code"]["table"][...])
    old = pretrained.styles.index("old")
    np.testing.assert_array_equal(transfer.style_code(pretrained, "old", None), table[old])

    result, views = transfer.stylize(pretrained, punch, "old")
    body = transfer.training_body(pretrained)
    frame = transfer.model_frame(pretrained, punch, body)
    expected = frame.from_model(transfer.stylize_positions(pretrained, frame.to_model(punch.positions), table[old]))
    np.testing.assert_allclose(result, expected, rtol=1e-6, atol=1e-6)
    assert result.shape == punch.positions.shape
    assert sorted(views) == ["content", "result"]  # no reference clip to show
    # Another style gives another result; strength mixes from the content's own code as with a clip.
    assert not np.allclose(transfer.stylize(pretrained, punch, "proud")[0], result, atol=1e-3)
    half, _ = transfer.stylize(pretrained, punch, "old", 0.5)
    own = transfer.reference_code(pretrained, punch, body)
    code = inference.strengthened(own, table[old], 0.5)
    np.testing.assert_allclose(
        half, frame.from_model(transfer.stylize_positions(pretrained, frame.to_model(punch.positions), code)),
        rtol=1e-6, atol=1e-6)


def test_an_unknown_style_name_lists_the_runs_styles(pretrained, punch):
    with pytest.raises(transfer.TransferError, match="unknown style 'elderly'; this run knows: angry, .*old"):
        transfer.stylize(pretrained, punch, "elderly")
    with pytest.raises(transfer.TransferError, match=r"passed as transfer.load_clip\(path\)"):
        transfer.stylize(pretrained, punch, "old_01_000.bvh")


def test_a_run_without_a_code_per_style_refuses_a_name(tiny_run, punch):
    run = inference.load_run(tiny_run.workdir)
    assert not run.codes_per_style
    with pytest.raises(RunError, match="takes its style code from a reference clip only"):
        transfer.stylize(run, punch, run.styles[0])


def test_style_label_on_the_command_line(pretrained, xia_dir, tiny_run, tmp_path, capsys):
    out = tmp_path / "o" / "punch_old.bvh"
    code = main(["stylize", "--content", str(xia_dir / "neutral_18_000.bvh"), "--style-label", "old",
                 "--out", str(out), "--ik-steps", "0"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert "in the style 'old' (the run's learned code)" in printed.out
    assert bvh.read(out).num_frames == bvh.read(xia_dir / "neutral_18_000.bvh").num_frames
    np.testing.assert_allclose(np.load(out.with_suffix(".npy")),
                               transfer.stylize(pretrained, transfer.load_clip(xia_dir / "neutral_18_000.bvh"),
                                                "old")[0], rtol=1e-5, atol=1e-5)

    code = main(["generate", "--action", "walk", "--style-label", "old", "--n", "1", "--out", str(tmp_path / "g"),
                 "--ik-steps", "0"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert "'walk' in the style 'old'" in printed.out and "IK on the training skeleton" in printed.out
    assert (tmp_path / "g" / "walk_00.bvh").is_file()

    for args, needle in ((["--style-label", "elderly"], "unknown style 'elderly'"),
                         (["--style-label", "old", "--ckpt", str(tiny_run.workdir)], "a reference clip only")):
        bad = tmp_path / "bad" / "x.bvh"
        code = main(["stylize", "--content", str(xia_dir / "neutral_18_000.bvh"), "--out", str(bad)] + args)
        err = capsys.readouterr().err
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
        assert not bad.parent.exists()
    with pytest.raises(SystemExit):  # argparse: one of the two, not both
        main(["stylize", "--content", "a.bvh", "--style", "b.bvh", "--style-label", "old", "--out", "c.bvh"])
    assert "not allowed with argument" in capsys.readouterr().err
