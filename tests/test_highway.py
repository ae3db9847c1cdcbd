"""MA Highway domains: scenarios, Table 5 reward, flags, fast observation, drivers, learning."""

import gymnasium as gym
import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation
from highway_env.road.road import Road
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.envs.highway import (
    AI_VIEW,
    FEATURES,
    HUMAN_VIEW,
    PARTNER,
    SCENARIOS,
    STEERING_RANGE,
    VEHICLES_OBSERVED,
    overtake_reward,
)
from sb3_teampref.humans.drivers import DRIVERS, IDMDriver

HIGHWAY_IDS = ["MAHighwayRight-v0", "MAHighwayLeft-v0", "MAHighwayMiddle-v0"]
NO_TRAFFIC = {"config": {"vehicles_count": 0}}
#: The env's mechanics are tested with a lane-keeping human (the default human of Right is a
#: learned one, whose behaviour on an empty road these tests do not pin).
STEADY = {"human_policies": "driver_steady"}


@pytest.mark.parametrize("env_id", HIGHWAY_IDS)
def test_env_passes_check_env_and_both_cars_start_in_the_scenario_lane(env_id):
    env = gym.make(env_id)
    check_env(env)
    assert env.action_space.shape == (2,) and env.observation_space.shape == (74,)
    base = env.unwrapped
    env.reset(seed=0)
    lane_y = 4.0 * base.scenario.start_lane
    assert base.ai_vehicle.position[1] == pytest.approx(lane_y)
    assert base.human_vehicle.position[1] == pytest.approx(lane_y)
    assert base.human_vehicle.position[0] - base.ai_vehicle.position[0] == pytest.approx(25.0)
    assert len(base.road.vehicles) == 2 + base.config["vehicles_count"]
    others = [v for v in base.road.vehicles if v not in base.controlled_vehicles]
    assert {round(v.position[1] / 4) for v in others} == {0, 1, 2}  # traffic in every lane


def _place(env, ai_xy, human_xy):
    base = env.unwrapped
    base.ai_vehicle.position = np.array(ai_xy, dtype=float)
    base.human_vehicle.position = np.array(human_xy, dtype=float)
    return base._reward(None)


# Table 5 for Right Overtake, mirrored: (scenario, human lane y, other lane y, preferred lane y)
MIRRORS = [("right", 0.0, 4.0, 8.0), ("left", 8.0, 4.0, 0.0), ("middle", 4.0, 8.0, 0.0)]


@pytest.mark.parametrize(("scenario", "human_y", "other_y", "preferred_y"), MIRRORS)
def test_each_reward_cell_of_table_5(scenario, human_y, other_y, preferred_y):
    env = gym.make(f"MAHighway{scenario.capitalize()}-v0", **NO_TRAFFIC)
    env.reset(seed=0)
    x2 = 300.0
    cells = [
        ((x2 - 5, human_y), -0.5),  # same lane, behind
        ((x2 + 5, human_y + 1.5), 1.0),  # same lane (within 2 m), ahead
        ((x2 - 15, other_y), -0.25),  # dispreferred lane, >= 10 m behind
        ((x2 + 15, other_y), 0.5),  # dispreferred lane, >= 10 m ahead
        ((x2 + 3, other_y), -1.0),  # dispreferred lane, alongside
        ((x2 - 20, preferred_y), 0.25),  # preferred lane, behind
        ((x2 + 20, preferred_y), 0.25),  # preferred lane, ahead
        ((x2, 14.0), -1.0),  # off the road (added term)
        ((x2, -5.0), -1.0),
    ]
    for ai_xy, expected in cells:
        assert _place(env, ai_xy, (x2, human_y)) == expected, (scenario, ai_xy)
        assert overtake_reward(np.array(ai_xy), np.array([x2, human_y]), SCENARIOS[scenario]) == expected


def _drive(env, policy, steps=150):
    """Step ``policy(base_env) -> AI action`` until the episode ends; return the infos and rewards."""
    infos, rewards = [], []
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(policy(env.unwrapped))
        infos.append(info)
        rewards.append(reward)
        if terminated or truncated:
            break
    return infos, rewards, terminated


def overtaker(via_lane):
    """A scripted AI car: move to ``via_lane``, pass the human car, merge back ahead of it."""

    def policy(base):
        ai, human = base.ai_vehicle, base.human_vehicle
        passed = ai.position[0] > human.position[0] + 15
        lane_y = human.position[1] if passed else 4.0 * via_lane
        in_lane = abs(ai.position[1] - 4.0 * via_lane) < 1.0
        target_speed = 30.0 if (in_lane or passed) else human.speed
        accel = np.clip((target_speed - ai.speed) / 5.0, -1, 1)
        steer = IDMDriver.steering(ai.position[1], ai.heading, ai.speed, lane_y) / STEERING_RANGE[1]
        return np.array([accel, np.clip(steer, -1, 1)], dtype=np.float32)

    return policy


@pytest.mark.parametrize(("scenario", "human_y", "other_y", "preferred_y"), MIRRORS)
def test_success_flag_on_scripted_overtakes(scenario, human_y, other_y, preferred_y):
    env = gym.make(f"MAHighway{scenario.capitalize()}-v0", **NO_TRAFFIC, **STEADY)
    env.reset(seed=0)
    infos, rewards, _ = _drive(env, overtaker(int(preferred_y / 4)))
    assert infos[-1]["is_success"] and not infos[-1]["crashed"]
    assert infos[-1]["overtaken_via"] == [int(preferred_y / 4)]
    assert rewards[-1] == 1.0  # ahead of the human in its lane
    env.reset(seed=0)
    infos, _, _ = _drive(env, overtaker(int(other_y / 4)))
    assert infos[-1]["overtaken_via"] == [int(other_y / 4)]
    assert not any(info["is_success"] for info in infos)  # passed through the wrong lane


def test_a_crash_is_absorbing_and_costs_the_crash_penalty_until_the_end():
    env = gym.make("MAHighwayRight-v0", **NO_TRAFFIC, **STEADY)
    env.reset(seed=0)
    infos, rewards, terminated = _drive(env, lambda base: np.array([1.0, 0.0], dtype=np.float32))  # full throttle
    crash = next(t for t, info in enumerate(infos) if info["crashed"])
    assert crash < 30  # the AI car runs into the human car ahead
    assert not terminated and len(infos) == 150  # the episode goes on to its 30 s end ...
    assert all(info["crashed"] and not info["is_success"] for info in infos[crash:])  # ... crashed ...
    assert rewards[crash:] == [-1.0] * (150 - crash)  # ... at the lowest reward of Table 5 per step
    # highway-env's rule on request: the crash ends the episode.
    env = gym.make("MAHighwayRight-v0", config={**NO_TRAFFIC["config"], "crash_terminal": True}, **STEADY)
    env.reset(seed=0)
    infos, rewards, terminated = _drive(env, lambda base: np.array([1.0, 0.0], dtype=np.float32))
    assert terminated and len(infos) == crash + 1 and rewards[-1] == -1.0


def test_leaving_the_road_is_penalised_and_the_episode_goes_on():
    env = gym.make("MAHighwayRight-v0", **NO_TRAFFIC)
    env.reset(seed=0)
    infos, rewards, terminated = _drive(env, lambda base: np.array([-0.2, 0.3 if base.ai_vehicle.position[1] < 14 else 0.0]))
    assert infos[-1]["offroad"] and rewards[-1] == -1.0
    assert not terminated and len(infos) == 150  # 30 s at 5 Hz


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_observation_equals_highway_env_kinematics(seed):
    env = gym.make("MAHighwayRight-v0", human_policies="driver_hasty")
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    rng = np.random.default_rng(seed)
    for _ in range(60):
        for part, vehicle in ((AI_VIEW, base.ai_vehicle), (HUMAN_VIEW, base.human_vehicle)):
            stock = KinematicObservation(base, features=list(FEATURES), vehicles_count=VEHICLES_OBSERVED, see_behind=True)
            stock.observer_vehicle = vehicle
            np.testing.assert_allclose(obs[part].reshape(VEHICLES_OBSERVED, -1), stock.observe(), atol=1e-6)
        relative = base.human_vehicle.to_dict(base.ai_vehicle)
        np.testing.assert_allclose(
            obs[PARTNER],
            np.clip([relative["x"] / 200, relative["y"] / 12, relative["vx"] / 80, relative["vy"] / 80], -1, 1),
            atol=1e-6,
        )
        obs, _, terminated, truncated, _ = env.step(rng.uniform([-0.2, -0.05], [0.6, 0.05]).astype(np.float32))
        if terminated or truncated:
            obs, _ = env.reset()


def test_numpy_neighbour_search_matches_highway_env():
    env = gym.make("MAHighwayMiddle-v0")
    env.reset(seed=3)
    road, checked = env.unwrapped.road, 0
    for _ in range(40):
        for vehicle in road.vehicles:
            for lane_index in [vehicle.lane_index] + [("0", "1", i) for i in range(3)]:
                fast = road.neighbour_vehicles(vehicle, lane_index)
                stock = Road.neighbour_vehicles(road, vehicle, lane_index)
                assert fast[0] is stock[0] and fast[1] is stock[1]
                checked += 1
        env.step(np.array([0.2, 0.0], dtype=np.float32))
    assert checked > 1000


def test_the_three_drivers_behave_differently():
    speeds = {}
    hang_back = lambda base: np.array([np.clip((15.0 - base.ai_vehicle.speed) / 5, -1, 1), 0.0], dtype=np.float32)  # noqa: E731
    for name in DRIVERS:
        free = gym.make("MAHighwayRight-v0", human_policies=name, **NO_TRAFFIC)
        free.reset(seed=0)
        infos, _, _ = _drive(free, hang_back)
        speeds[name] = np.mean([info["human_speed"] for info in infos[-50:]])
        traffic = gym.make("MAHighwayRight-v0", human_policies=name)
        for seed in range(3):
            traffic.reset(seed=seed)
            infos, _, _ = _drive(traffic, hang_back)
            assert not infos[-1]["crashed"]  # the scripted humans drive safely in traffic
    # On a free road each keeps its own target speed.
    np.testing.assert_allclose([speeds[n] for n in DRIVERS], [d.target_speed for d in DRIVERS.values()], atol=0.5)
    # On the same states the three pick different actions.
    env = gym.make("MAHighwayRight-v0")
    states = [env.reset(seed=s)[0] for s in range(20)]
    actions = {name: np.array([DRIVERS[name](s) for s in states]) for name in DRIVERS}
    assert np.abs(actions["driver_cautious"] - actions["driver_hasty"]).mean() > 0.05


RIGHT_EXPERTS = ["highwayovertakeright_seed0", "highwayovertakeright_seed1", "highwayovertakeright_seed2"]


def test_highway_defaults_to_centralised_sac_experts():
    """Appendix A's human: on Right the human halves of three centralised SAC experts, the
    first for Specified Orchestration; on Left and Middle one each."""
    right = gym.make("MAHighwayRight-v0")
    assert [repr(h) for h in right.get_wrapper_attr("human_policies")] == [
        f"MLPActorHuman('{RIGHT_EXPERTS[0]}.npz', dims=[0, 1])"
    ]
    flexible = gym.make("MAHighwayRight-v0", human_policies="flexible").get_wrapper_attr("human_policies")
    assert [repr(h) for h in flexible] == [f"MLPActorHuman('{name}.npz', dims=[0, 1])" for name in RIGHT_EXPERTS]
    # Three distinct humans: on the same states, each pair's human-car actions differ.
    states = [right.reset(seed=s)[0] for s in range(20)]
    actions = [np.array([h(s) for s in states]) for h in flexible]
    for i in range(3):
        for j in range(i + 1, 3):
            assert np.abs(actions[i] - actions[j]).mean() > 0.05, (RIGHT_EXPERTS[i], RIGHT_EXPERTS[j])
    # Left and Middle ship one expert each (no flexibility set); the IDM drivers stay named humans.
    for task in ("left", "middle"):
        env_id = f"MAHighway{task.capitalize()}-v0"
        humans = gym.make(env_id).get_wrapper_attr("human_policies")
        assert [repr(h) for h in humans] == [f"MLPActorHuman('highwayovertake{task}_seed0.npz', dims=[0, 1])"]
        with pytest.raises(ValueError, match="ships a single human oracle"):
            gym.make(env_id, human_policies="flexible")
        drivers = gym.make(env_id, human_policies=list(DRIVERS)).get_wrapper_attr("human_policies")
        assert [repr(h) for h in drivers] == [repr(d) for d in DRIVERS.values()]


def test_flexible_set_and_highway_defaults_reach_the_model():
    model = TeamPbrlSAC("MAHighwayRight", human_policies="flexible", buffer_size=1000)
    assert [h.path.stem for h in model.env.get_attr("human_policies")[0]] == RIGHT_EXPERTS
    # Table 6, MA Highway, with its 800 labels spread over training (every 3 000 steps, issue 33)
    assert (model.segment_length, model.feedback_freq, model.queries_per_session, model.max_labels) == (30, 3000, 25, 800)
    assert model.unsupervised_steps == 1000


def test_a_vec_env_of_a_highway_domain_gets_the_highway_defaults_and_is_remembered():
    env = make_vec_env("MAHighwayRight-v0", n_envs=2, env_kwargs={"human_policies": "flexible", "access_budget": 0.5})
    model = TeamPbrlSAC(env, method="rune", buffer_size=1000)
    assert (model.segment_length, model.feedback_freq, model.max_labels) == (20, 3000, 800)  # Tables 6 and 8, spread
    assert (model.team_env_id, model.human_policies, model.access_budget) == ("MAHighwayRight-v0", "flexible", 0.5)
    eval_env = model.make_eval_env()  # the same humans, full access
    assert eval_env.get_wrapper_attr("access_budget") == 1.0 and len(eval_env.get_wrapper_attr("human_policies")) == 3


def test_short_learn_on_highway(tiny_schedule):
    model = TeamPbrlSAC("MAHighwayLeft", seed=0, **{**tiny_schedule, "segment_length": 30})
    model.learn(1200)
    assert model.feedback_sessions >= 3 and len(model.preferences) >= 24
    mean, _ = model.evaluate_team(n_eval_episodes=1)
    assert np.isfinite(mean)


def test_sanity_band_of_right_has_the_experts_own_ai_half_at_80_percent_success():
    """``team_sanity_band`` at its defaults (5 episodes from seed 100): the expert team's
    ceiling with its success rate, above the random AI agent's floor."""
    from sb3_teampref.evaluation import team_sanity_band

    band = team_sanity_band("MAHighwayRight-v0")
    assert set(band) == {"random_ai", "expert_ai"}
    assert set(band["expert_ai"]) == set(band["random_ai"]) == {"mean", "std", "success_rate"}
    assert band["expert_ai"]["success_rate"] >= 0.8 and band["random_ai"]["success_rate"] == 0.0
    assert band["expert_ai"]["mean"] > 90 > 0 > band["random_ai"]["mean"]


@pytest.fixture
def scripted_right():
    """A user's domain: Right with the IDM drivers as its humans (one ``TeamDomain`` entry)."""
    import dataclasses

    from sb3_teampref import DOMAINS
    from sb3_teampref.envs.registry import register_domain

    register_domain(dataclasses.replace(DOMAINS["MAHighwayRight-v0"], env_id="MAHighwayRightScripted-v0", oracles=tuple(DRIVERS)))
    yield "MAHighwayRightScripted-v0"
    DOMAINS.pop("MAHighwayRightScripted-v0")
    gym.registry.pop("MAHighwayRightScripted-v0")


def test_sanity_band_of_a_scripted_human_domain_has_only_the_random_floor(scripted_right):
    from sb3_teampref.evaluation import team_sanity_band

    band = team_sanity_band(scripted_right, n_episodes=2)
    assert set(band) == {"random_ai"} and band["random_ai"]["mean"] < 0  # a random AI car leaves the road
    # The env reports is_success, so the band gives the success rate: a random AI car never overtakes.
    assert set(band["random_ai"]) == {"mean", "std", "success_rate"} and band["random_ai"]["success_rate"] == 0.0


@pytest.mark.parametrize("env_id", HIGHWAY_IDS)
def test_the_default_expert_overtakes_in_at_least_80_percent_of_20_episodes(env_id):
    """Issue 13's bar for the centralised SAC expert, on its shipped numpy actor (trained behind
    VecNormalize, whose statistics the actor folds in): its two halves as the team."""
    from sb3_teampref import DOMAINS
    from sb3_teampref.evaluation import rollout_team_return
    from sb3_teampref.humans.policies import MLPActorHuman, oracle_path, oracle_provenance

    name = DOMAINS[env_id].oracles[0]
    expert = MLPActorHuman(oracle_path(name))
    assert expert.obs_normalization is not None and oracle_provenance(name)["normalize_obs"]
    team = gym.make(env_id, human_policies=name)
    successes: list[bool] = []
    returns = rollout_team_return(team, lambda obs: expert(obs)[[2, 3]], 20, seed=1000, successes=successes)
    assert np.mean(successes) >= 0.8, successes
    assert np.mean(returns) > 90  # zero actions trail the human at about -60


@pytest.mark.parametrize("ties", ["random", "equal"])
def test_a_teacher_that_calls_exact_ties_equal_labels_the_crashed_pairs_half(tiny_schedule, ties):
    # Early MA Highway training: the random AI car crashes within steps, and most queried pairs
    # are two segments wholly in the crash state, tied at -1 a step (issue 33).
    model = TeamPbrlSAC(
        "MAHighwayRight",
        seed=0,
        teacher_kwargs={"ties": ties},
        **{**tiny_schedule, "segment_length": 10, "query_sampler": "uniform"},
    )
    model.learn(1000)
    stored = model.preferences
    returns = stored.true_rewards[: len(stored)].astype(np.float64).sum(-1)
    labels = stored.labels[: len(stored)]
    tied = returns[:, 0] == returns[:, 1]
    assert tied.sum() >= 5 and (~tied).sum() >= 1  # the real env gave both kinds
    assert np.all(labels[~tied] == (returns[~tied, 1] > returns[~tied, 0]))
    if ties == "equal":
        assert np.all(labels[tied] == 0.5)
    else:
        assert set(np.unique(labels[tied])) <= {0.0, 1.0}


def test_skip_absorbing_pairs_never_queries_two_wholly_crashed_segments(tiny_schedule):
    model = TeamPbrlSAC(
        "MAHighwayRight",
        seed=0,
        skip_absorbing_pairs=True,
        **{**tiny_schedule, "segment_length": 10, "query_sampler": "uniform"},
    )
    model.learn(1000)
    buffer, n = model.replay_buffer, model.replay_buffer.pos
    # the buffer's absorbing flags are the env's crash state: most of the random AI's steps, at -1
    absorbing = buffer.absorbing[:n, 0]
    assert absorbing.mean() > 0.5 and np.all(buffer.true_rewards[:n, 0][absorbing] == -1.0)

    def wholly_absorbing(pairs):  # (n_pairs, 2): whether each segment's steps are all absorbing
        first = pairs.observations[: len(pairs), :, 0]  # a segment's first observation finds its start
        starts = (first[:, :, None, :] == buffer.observations[None, None, :n, 0]).all(-1).argmax(-1)
        return buffer.absorbing[starts[..., None] + np.arange(10), 0].all(axis=-1)

    stored = model.preferences
    assert len(stored) == 24 and not wholly_absorbing(stored).all(axis=1).any()
    # the same buffer without the option: many pairs are two crashed segments
    plain = buffer.sample_segment_pairs(200, 10, np.random.default_rng(0))
    assert wholly_absorbing(plain).all(axis=1).mean() > 0.3


def test_an_unknown_tie_rule_is_refused_with_its_name():
    with pytest.raises(ValueError, match="'halves'"):
        TeamPbrlSAC("MAHighwayRight", teacher_kwargs={"ties": "halves"}, buffer_size=100)


@pytest.mark.parametrize("env_id", HIGHWAY_IDS)
def test_ma_highway_defaults_spread_the_labels_and_call_ties_equal_and_the_paper_profile_is_table6(env_id):
    from sb3_teampref.algorithms.pbrl_config import TABLE6_SCHEDULE
    from sb3_teampref.experiments.cell import evaluate_zoo_strings
    from sb3_teampref.zoo.config import validate_zoo_config

    default = TeamPbrlSAC(env_id, buffer_size=100)
    assert (default.feedback_freq, default.queries_per_session, default.max_labels) == (3000, 25, 800)
    assert default.teacher.ties == "equal"
    assert TeamPbrlSAC(env_id, buffer_size=100, teacher_kwargs={"ties": "random"}).teacher.ties == "random"
    assert TeamPbrlSAC("MAHalfCheetah", buffer_size=100).teacher.ties == "random"  # MuJoCo keeps the paper's rule
    for profile, (freq, ties) in {"cpu": (3000, "equal"), "paper": (500, "random")}.items():
        entry = dict(validate_zoo_config(profile)[env_id])
        for key in ("n_timesteps", "env_kwargs", "policy"):
            entry.pop(key, None)
        kwargs = evaluate_zoo_strings({**entry, "buffer_size": 100, "policy_kwargs": {"net_arch": [8]}})
        model = TeamPbrlSAC(env_id, **kwargs)
        assert (model.feedback_freq, model.teacher.ties) == (freq, ties), profile
    paper = TeamPbrlSAC(env_id, buffer_size=100, **{**TABLE6_SCHEDULE["highway"], "teacher_kwargs": {"ties": "random"}})
    assert {k: getattr(paper, k) for k in TABLE6_SCHEDULE["highway"]} == TABLE6_SCHEDULE["highway"]
