"""Robot.from_urdf and Robot.to_urdf against ``ftw urdf`` and ``ftw evaluate
ARM.urdf --task KIND`` (issue 38)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLES, cli, cli_json

ARM = EXAMPLES / "arms" / "kuka-iiwa7-r800.toml"


def test_to_urdf_is_what_ftw_urdf_writes(ftw, tmp_path):
    out = tmp_path / "iiwa.urdf"
    cli("urdf", ARM, "-o", out)
    assert ftw.Robot(ARM).to_urdf() == out.read_text()


def test_from_urdf_path_and_text_evaluate_as_the_cli(ftw, tmp_path):
    path = tmp_path / "iiwa.urdf"
    path.write_text(ftw.Robot(ARM).to_urdf())
    want = cli_json("evaluate", path, "--task", "spatial-pose", "--grid", "0.2", "--orientations", "8")
    for source in (path, str(path), path.read_text()):
        robot = ftw.Robot.from_urdf(source, task="spatial-pose")
        assert robot.joints == 7 and robot.task == "spatial-pose"
        est = ftw.evaluate(robot, grid=0.2, orientations=8, map=False)
        assert (est.s_f, est.s_0max) == (want["s_f"], want["s_0max"])
    # The same sizes as the robot file itself, to the bit.
    own = ftw.evaluate(ftw.Robot(ARM), grid=0.2, orientations=8, map=False)
    assert (own.s_f, own.s_0max) == (want["s_f"], want["s_0max"])


def test_from_urdf_fk_is_the_urdf_chain(ftw):
    robot = ftw.Robot(ARM)
    back = ftw.Robot.from_urdf(robot.to_urdf(), task="spatial-pose")
    rng = np.random.default_rng(38)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, 7)
        assert np.abs(back.fk(q) - robot.fk(q)).max() < 1e-9


def test_from_urdf_names_the_joint_it_cannot_model(ftw):
    text = ftw.Robot(ARM).to_urdf().replace('type="revolute"', 'type="prismatic"', 1)
    with pytest.raises(ftw.SpecError, match='joint "joint1": is a "prismatic" joint'):
        ftw.Robot.from_urdf(text, task="spatial-pose")
    with pytest.raises(ftw.SpecError, match="task"):
        ftw.Robot.from_urdf(text, task="spatial")
