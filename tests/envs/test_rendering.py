"""Offscreen rendering: gymnasium's rgb_array mode and the MP4 written by ``at-suite run --video``."""

import gymnasium
import imageio_ffmpeg
import numpy as np
import pytest

import at_suite
from at_suite.cli import main


@pytest.mark.slow
def test_rgb_array_frames_show_the_scene_and_change_with_it():
    env = gymnasium.make(at_suite.gym_id("BallValve"), render_mode="rgb_array", width=96, height=80)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (80, 96, 3) and first.dtype == np.uint8
    assert first.std() > 10  # not a blank frame
    for _ in range(10):
        env.step(np.r_[0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0])  # move the arm down
    assert np.abs(env.render().astype(int) - first.astype(int)).mean() > 0.5
    env.close()


@pytest.mark.slow
def test_run_video_writes_a_playable_mp4(tmp_path):
    video = tmp_path / "run.mp4"
    assert main(["run", "ball_valve", "--action", "push_turn", "--policy", "servo", "--episodes", "1",
                 "--horizon", "20", "--video", str(video), "--quiet"]) == 0
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    assert (w, h) == (256, 256) and len(frames) >= 10
    assert frames[0].std() > 10


@pytest.mark.slow
def test_evaluate_video_of_a_sequential_reach_episode(tmp_path):
    video = tmp_path / "sequential_reach.mp4"
    assert main(["evaluate", "--env", "SequentialReach", "--model", "random", "--episodes", "1", "--seed", "20000",
                 "--horizon", "20", "--workers", "1", "--video", str(video), "--quiet"]) == 0
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    assert len(frames) >= 10 and frames[0].std() > 10
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5  # the arm moved
