"""Page 3's demo replays: joint policies that succeed, played in the env and replayed on the page.

As the labelling page draws the segments it shows from the env, a demo is not a video file:
:func:`record_demo` plays the demo's scripted person (:data:`~sb3_teampref.study.protocol.DEMO_PERSONS`)
with its helper in ``TeamKitchen`` and keeps the kitchen's :meth:`~sb3_teampref.envs.kitchen.TeamKitchenEnv.state`
after every step; the page draws those frames as it draws the game.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sb3_teampref.envs.kitchen import PlanPerson, ReactivePerson, ScriptedPerson, TeamKitchenEnv

if TYPE_CHECKING:
    from sb3_teampref.study.protocol import Demo, StudyProtocol

__all__ = ["check_demos", "demo_person", "record_demo"]


def demo_person(name: str) -> ScriptedPerson:
    """The scripted person of a demo.

    :param name: ``"rigid_plan"`` (the rigid case's plan), ``"solo_plan"`` (all alone),
        ``"adapting"`` (reads the helper, takes its dish) or ``"own_strategy"`` (its own dish).
    """
    persons = {
        "rigid_plan": lambda: PlanPerson("rigid"),
        "solo_plan": lambda: PlanPerson("solo"),
        "adapting": lambda: ReactivePerson(adapt=True),
        "own_strategy": lambda: ReactivePerson(adapt=False),
    }
    if name not in persons:
        raise ValueError(f"unknown demo person {name!r}; the demo persons are {sorted(persons)}")
    return persons[name]()


def record_demo(protocol: StudyProtocol, demo: Demo) -> list[dict[str, Any]]:
    """The kitchen's state at the reset and after every step of the demo, up to its delivery.

    :param protocol: gives the layout and the step limit.
    :param demo: the person, the helper and the seed.
    :raises ValueError: when the pair does not deliver a soup within ``max_steps``.
    """
    env = TeamKitchenEnv(protocol.layout, helper=demo.helper)
    person = demo_person(demo.person)
    env.reset(seed=demo.seed)
    frames = [env.state()]
    for _ in range(protocol.max_steps):
        _, _, terminated, _, _ = env.step(person.act(env))
        frames.append(env.state())
        if terminated:
            return frames
    raise ValueError(
        f"demo {demo.title!r} ({demo.person} with the {demo.helper} helper, seed {demo.seed}) does not deliver a soup "
        f"within max_steps={protocol.max_steps}; a demo shows a joint policy that succeeds"
    )


def check_demos(protocol: StudyProtocol) -> None:
    """Refuse a protocol whose demos do not all succeed (see :func:`record_demo`)."""
    for demo in protocol.demos:
        record_demo(protocol, demo)
