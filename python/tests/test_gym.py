"""The Gymnasium environment: Gymnasium's own checker, the designed controller as a policy,
determinism under a seed."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import maglev  # noqa: E402
import maglev.gym  # noqa: E402
from conftest import ROOT  # noqa: E402

STRAIGHT = ROOT / "scenarios/straight-ride.json"


# The checker's advice (a normalised action space, bounded observations) is advice: the
# actions are volts and the observations metres, A and m/s, as the module documents.
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_the_environment_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = maglev.gym.LevitationEnv(STRAIGHT)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (4,) and env.observation_space.shape == (12,)
    assert env.action_space.high[0] == env.design.controller["voltage_limit"]


def episode(env, seed, policy=None, **options):
    reset_options = {"load": options["options_load"]} if "options_load" in options else None
    observation, _ = env.reset(seed=seed, options=reset_options)
    policy = policy or maglev.gym.state_controller(env)
    observations, rewards = [observation], []
    while True:
        observation, reward, terminated, truncated, info = env.step(policy(observation))
        observations.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), terminated, info


def test_the_designed_state_controller_lifts_and_keeps_the_vehicle_levitating_for_2_s():
    env = maglev.gym.LevitationEnv(STRAIGHT, episode_time=2.0)
    observations, rewards, terminated, info = episode(env, seed=0)
    assert not terminated, info
    assert info["time"] == pytest.approx(2.0, abs=env.dt)
    gaps = observations[:, :4]
    assert gaps[0].min() > 0.0039  # it starts at rest on the lower stops, 4 mm
    last_half_second = gaps[-int(0.5 / env.dt) :]
    assert np.abs(last_half_second - 0.0025).max() < 20e-6
    # The reward is the squared distance from the set point in mm: near zero at the end.
    assert rewards[-1] > -1e-3 and rewards[0] < -1.0


def test_a_policy_that_switches_the_coils_off_never_lifts():
    env = maglev.gym.LevitationEnv(STRAIGHT, episode_time=0.2)
    observations, _, terminated, _ = episode(env, 0, policy=lambda o: np.zeros(4))
    assert not terminated
    assert observations[:, :4].min() > 0.0039


def test_the_same_seed_gives_the_same_episode_and_noise_follows_the_seed():
    scenario = maglev.Scenario.load(STRAIGHT)
    scenario["/controller/gap_noise_rms"] = 2e-6
    env = maglev.gym.LevitationEnv(scenario, episode_time=0.05)
    a, ra, _, _ = episode(env, seed=7)
    b, rb, _, _ = episode(env, seed=7)
    c, _, _, _ = episode(env, seed=8)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_actions_beyond_the_amplifier_are_clipped():
    env = maglev.gym.LevitationEnv(STRAIGHT, episode_time=0.01)
    env.reset(seed=0)
    limit = env.voltage_limit
    first, *_ = env.step(np.full(4, 10 * limit))
    env.reset(seed=0)
    second, *_ = env.step(np.full(4, limit))
    assert np.array_equal(first, second)


def test_a_magnet_pinned_on_the_upper_stop_ends_the_episode_and_bad_actions_are_refused():
    env = maglev.gym.LevitationEnv(STRAIGHT, episode_time=2.0)
    env.reset(seed=0)
    limit = env.voltage_limit
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    for _ in range(int(2.0 / env.dt)):
        _, reward, terminated, truncated, info = env.step(np.array([limit, limit, -limit, -limit]))
        if terminated or truncated:
            break
    assert terminated and reward == -100.0 and "upper stop" in info["failure"]
    assert info["time"] < 1.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))


LOAD = {"mass": 25.0, "position": [0.0, 0.0, 0.25], "inertia": [[0.552, 0, 0], [0, 1.151, 0], [0, 0, 1.443]]}


def test_a_load_on_board_is_carried_and_taken_up_by_the_designed_controller():
    env = maglev.gym.LevitationEnv(STRAIGHT, episode_time=2.0, load=LOAD)
    loaded, _, terminated, info = episode(env, seed=0)
    assert not terminated, info
    assert np.abs(loaded[-int(0.5 / env.dt) :, :4] - 0.0025).max() < 20e-6
    empty, _, _, _ = episode(env, seed=0, options_load=None)
    # The same gap, by another current: the coils carry the load's 245 N.
    assert not np.allclose(loaded[-1, 8:], empty[-1, 8:], atol=1e-3)
    with pytest.raises(maglev.InputError, match="load.mass"):
        maglev.gym.LevitationEnv(STRAIGHT, load={"mass": -1.0, "position": [0, 0, 0]})
    with pytest.raises(ValueError, match="unknown"):
        env.reset(options={"mass": 3})
