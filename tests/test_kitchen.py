"""TeamKitchen-v0, the team cooperation study's game: mechanics, events, helpers and plans."""

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

from sb3_teampref import DOMAINS
from sb3_teampref.envs.kitchen import (
    ACTIONS,
    COOK_TIME,
    DELIVERY_REWARD,
    LAYOUTS,
    PERSON_PLANS,
    RIGID_HELPER_PLAN,
    AdaptiveHelper,
    PlanPerson,
    ReactivePerson,
    Task,
    TeamKitchenEnv,
    adaptation_success,
    plan_progress,
    suggested_action,
    task_success,
)
from sb3_teampref.envs.kitchen.rules import DOWN, INTERACT, LEFT, RIGHT, STAY, UP

#: A corridor kitchen for the mechanics: the person at (1, 1), the helper at (1, 2).
CORRIDOR = """
XOVDX
X12.X
XXSXX
"""


def play(env, person, limit=200):
    """Step ``env`` (made by gym.make) with a scripted person until the episode ends."""
    obs, info = env.reset(seed=0)
    steps, infos = 0, []
    for steps in range(1, limit + 1):  # noqa: B007  (the count is returned)
        obs, reward, terminated, truncated, info = env.step(person.act(env.unwrapped))
        assert env.observation_space.contains(obs)
        infos.append(info)
        if terminated or truncated:
            break
    return steps, reward, terminated, infos


def test_registered_outside_the_pbrl_domains_with_a_person_or_a_joint_action_space():
    env = gym.make("TeamKitchen-v0")
    assert "TeamKitchen-v0" not in DOMAINS
    assert env.spec.max_episode_steps == 200
    assert env.action_space == gym.spaces.Discrete(6) and len(ACTIONS) == 6
    check_env(env.unwrapped)
    joint = gym.make("TeamKitchen-v0", helper=None)
    assert joint.action_space == gym.spaces.MultiDiscrete([6, 6])
    check_env(joint.unwrapped)


def test_the_rigid_pair_delivers_in_26_steps_and_the_person_adapts_at_the_passing_station():
    env = gym.make("TeamKitchen-v0", helper="rigid")
    steps, reward, terminated, infos = play(env, PlanPerson("rigid"))
    log = env.unwrapped.event_log
    assert (steps, reward, terminated) == (26, DELIVERY_REWARD, True)
    assert infos[-1]["task_success"] and infos[-1]["adaptation_success"] and infos[-1]["score"] == 20
    assert [e for info in infos for e in info["events"]] == [e.as_dict() for e in log]
    kinds = [(e.agent, e.type, e.item, e.where) for e in log if e.type in ("pick", "place", "deliver")]
    helper_dish = kinds.index(("helper", "place", "dish", "passing_station"))
    assert kinds.index(("person", "pick", "dish", "passing_station")) > helper_dish
    assert sum(k == ("person", "place", "onion", "oven") for k in kinds) == 2
    assert sum(k == ("helper", "place", "onion", "oven") for k in kinds) == 1
    (start,) = [e.step for e in log if e.type == "cook_start"]
    (ready,) = [e.step for e in log if e.type == "soup_ready"]
    assert ready == start + COOK_TIME
    assert plan_progress(PERSON_PLANS["rigid"], log, "person") == len(PERSON_PLANS["rigid"])
    assert plan_progress(RIGID_HELPER_PLAN, log, "helper") == len(RIGID_HELPER_PLAN)
    assert suggested_action(env.unwrapped, PERSON_PLANS["rigid"]) == STAY  # plan done


def test_the_person_alone_finishes_too_but_slower_and_without_adapting():
    env = gym.make("TeamKitchen-v0", helper="idle")
    steps, reward, terminated, infos = play(env, PlanPerson("solo"))
    assert (steps, reward, terminated) == (38, DELIVERY_REWARD, True)
    assert infos[-1]["task_success"] and not infos[-1]["adaptation_success"]
    assert all(e.agent in ("person", None) for e in env.unwrapped.event_log)


@pytest.mark.parametrize("priority", ["onions_first", "dish_first"])
def test_a_reactive_person_adapts_to_the_adaptive_helper_and_one_who_does_not_still_succeeds(priority):
    adapting = play(gym.make("TeamKitchen-v0", helper=AdaptiveHelper(priority)), ReactivePerson())
    sticking = play(gym.make("TeamKitchen-v0", helper=AdaptiveHelper(priority)), ReactivePerson(adapt=False))
    assert adapting[3][-1]["task_success"] and adapting[3][-1]["adaptation_success"]
    assert sticking[3][-1]["task_success"] and not sticking[3][-1]["adaptation_success"]
    assert adapting[0] < sticking[0] < 38


def test_the_adaptive_helper_chooses_its_sub_task_from_the_state():
    first_picks = {}
    for priority in ("onions_first", "dish_first"):
        env = gym.make("TeamKitchen-v0", helper=AdaptiveHelper(priority))
        env.reset(seed=0)
        while not env.unwrapped.event_log or env.unwrapped.event_log[-1].agent != "helper":
            env.step(STAY)
        first_picks[priority] = env.unwrapped.event_log[-1].item
    assert first_picks == {"onions_first": "onion", "dish_first": "dish"}
    # Two onions in the oven and one in the person's hand: no onion is missing, so the dish.
    kitchen = TeamKitchenEnv(helper=AdaptiveHelper("onions_first"))
    kitchen.reset(seed=0)
    assert kitchen.helper.task(kitchen) == Task("pick", "onion_dispenser", "onion")
    next(iter(kitchen.ovens.values())).onions = 2
    kitchen.chef("person").holding = "onion"
    assert kitchen.helper.task(kitchen) == Task("pick", "dish_dispenser", "dish")
    # Drawn per episode from the seed when no priority is given.
    drawn = set()
    for seed in range(8):
        kitchen = TeamKitchenEnv(helper="adaptive")
        kitchen.reset(seed=seed)
        drawn.add(kitchen.helper.episode_priority)
        again = kitchen.helper.episode_priority
        kitchen.reset(seed=seed)
        assert kitchen.helper.episode_priority == again
    assert drawn == {"onions_first", "dish_first"}


def test_every_pick_and_place_is_an_event_and_the_observation_follows():
    env = TeamKitchenEnv(helper="idle")
    obs0, _ = env.reset(seed=0)
    script = [UP, LEFT, INTERACT, DOWN, LEFT, INTERACT, INTERACT, UP, RIGHT, RIGHT, INTERACT]
    events = []
    for action in script:
        obs, reward, terminated, _, info = env.step(action)
        events += [(e["step"], e["type"], e["item"], e["where"], tuple(e["pos"])) for e in info["events"]]
        assert reward == 0 and not terminated
        if action == INTERACT and len(events) == 2:  # the onion on the counter (2, 0)
            index = env.surfaces.index((2, 0))
            assert obs[-3 * len(env.surfaces) :][3 * index] == 1.0
    assert events == [
        (3, "pick", "onion", "onion_dispenser", (1, 0)),
        (6, "place", "onion", "counter", (2, 0)),
        (7, "pick", "onion", "counter", (2, 0)),
        (11, "place", "onion", "oven", (1, 4)),
    ]
    assert env.ovens[(1, 4)].onions == 1 and env.chef("person").holding is None
    assert not task_success(env.event_log) and not adaptation_success(env.event_log)
    assert not np.array_equal(obs, obs0)


def test_agents_that_would_meet_or_swap_stay_and_one_may_follow_the_other():
    env = TeamKitchenEnv(layout=CORRIDOR, helper=None)
    env.reset(seed=0)
    env.step([RIGHT, STAY])  # into the helper, who stays
    env.step([RIGHT, LEFT])  # a swap
    assert [c.pos for c in env.chefs] == [(1, 1), (1, 2)]
    env.step([RIGHT, RIGHT])  # the helper steps on, the person follows
    assert [c.pos for c in env.chefs] == [(1, 2), (1, 3)]
    env.step([LEFT, STAY])
    env.step([RIGHT, LEFT])  # both into (1, 2)
    assert [c.pos for c in env.chefs] == [(1, 1), (1, 3)]
    assert env.chefs[0].facing == RIGHT and env.chefs[1].facing == LEFT


def test_state_is_json_for_a_page_and_both_renders_draw_the_kitchen():
    env = gym.make("TeamKitchen-v0", render_mode="ansi")
    env.reset(seed=0)
    env.step(UP)
    state = json.loads(env.unwrapped.to_json())
    assert state["grid"][2] == "X...X...X" and state["step"] == 1
    assert state["agents"][0] == {"name": "person", "pos": [1, 2], "facing": "up", "holding": None}
    assert state["ovens"] == [{"pos": [1, 4], "onions": 0, "cook_remaining": 0, "ready": False}]
    assert state["actions"] == list(ACTIONS) and state["legend"]["P"] == "passing_station"
    assert "1^" in env.render() and "step 1" in env.render()
    image = TeamKitchenEnv(render_mode="rgb_array", tile_size=8)
    image.reset(seed=0)
    frame = image.render()
    assert frame.shape == (7 * 8, 9 * 8, 3) and frame.dtype == np.uint8


def test_a_team_that_never_delivers_is_truncated_at_the_step_limit():
    env = gym.make("TeamKitchen-v0", helper="idle")
    env.reset(seed=0)
    for _ in range(200):
        *_, terminated, truncated, info = env.step(STAY)
    assert truncated and not terminated and not info["task_success"]


@pytest.mark.parametrize(
    ("kwargs", "action", "match"),
    [
        ({"layout": "kitchen9"}, None, "unknown kitchen layout 'kitchen9'"),
        ({"layout": CORRIDOR.replace(".", "Z")}, None, r"unknown characters \['Z'\]"),
        ({"layout": CORRIDOR.replace(".", "1")}, None, "exactly one '1'"),
        ({"layout": CORRIDOR.replace("S", "X")}, None, "has no serving_station"),
        ({"helper": "lazy"}, None, "unknown kitchen helper 'lazy'"),
        ({"render_mode": "human"}, None, "unknown render_mode 'human'"),
        ({}, 6, "bad person action 6"),
        ({}, -1, "bad person action -1"),
        ({}, 2.5, "bad person action 2.5"),
        ({}, "up", "bad person action 'up'"),
        ({"helper": None}, 3, "joint action"),
        ({"helper": None}, [0, 9], "bad helper action 9"),
    ],
)
def test_bad_inputs_get_an_error_naming_the_bad_value(kwargs, action, match):
    with pytest.raises(ValueError, match=match):
        env = TeamKitchenEnv(**kwargs)
        env.reset(seed=0)
        env.step(action)


def test_bad_scripts_get_an_error_naming_the_bad_value():
    with pytest.raises(ValueError, match="priority 'fast'"):
        AdaptiveHelper("fast")
    with pytest.raises(ValueError, match="person plan 'dance'"):
        PlanPerson("dance")
    with pytest.raises(ValueError, match="task event 'grab'"):
        Task("grab", "oven")
    with pytest.raises(ValueError, match="tile 'fridge'"):
        Task("pick", "fridge")
    with pytest.raises(RuntimeError, match="reset"):
        TeamKitchenEnv().step(STAY)


def test_the_guide_example_plays_the_rigid_pair(capsys):
    page = (Path(__file__).parents[1] / "docs" / "guide" / "kitchen.md").read_text()
    (block,) = re.findall(r"^```python\n(.*?)^```", page, re.M | re.S)
    exec(compile(block, "kitchen.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["26", "True", "True"]


def test_the_guide_draws_the_shipped_study_layout():
    page = (Path(__file__).parents[1] / "docs" / "guide" / "kitchen.md").read_text()
    (block,) = re.findall(r"^```text\n(.*?)^```", page, re.M | re.S)
    assert [line[:9] for line in block.splitlines()] == LAYOUTS["study"].split()
