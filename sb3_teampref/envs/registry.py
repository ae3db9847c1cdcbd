"""The paper's team domains and their Gymnasium registration.

Each domain is one :class:`TeamDomain` entry: the base env, the human's and the AI agent's
action indices (paper, Table 4) and the shipped human oracles. ``import sb3_teampref``
registers every entry, so ``gym.make("MAHalfCheetah-v0")`` and
``TeamPbrlSAC("MAHalfCheetah")`` both work.

Any other Gymnasium id with a ``Box`` action space (``"HalfCheetah-v5"``) is a single-agent team:
:func:`make_env` builds it as ``TeamEnv(gym.make(env_id))``, with no human.
"""

from __future__ import annotations

import difflib
import functools
import inspect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator

from sb3_teampref.envs.team_env import TeamEnv, check_human_after_budget, check_no_human_settings
from sb3_teampref.humans.policies import HumanPolicySpec

__all__ = [
    "DOMAINS",
    "FLEXIBLE",
    "HUMAN_ENV_KWARGS",
    "TRACKING_CAMERA",
    "TeamDomain",
    "check_team_env_kwargs",
    "domain_human_policies",
    "env_family",
    "is_single_agent_id",
    "make_env",
    "make_team_env",
    "register_domain",
    "resolve_env_id",
    "team_env_ids",
]

#: ``human_policies=FLEXIBLE`` asks for a domain's Human Flexibility set: all its shipped
#: oracles, one drawn per episode (the paper's 1-out-of-N, N = 3).
FLEXIBLE = "flexible"
#: The MA MuJoCo domains' base env kwargs: render through the XML's ``track`` camera, which
#: follows the body's centre of mass. Gymnasium 1.x renders through a free camera by default,
#: fixed in space unless ``default_camera_config`` tracks a body (not HalfCheetah's, Ant's or
#: Swimmer's), so the body leaves a video after a few seconds. A ``camera_id`` or
#: ``camera_name`` of the user's replaces it.
TRACKING_CAMERA: dict[str, Any] = {"camera_name": "track"}


@dataclass(frozen=True)
class TeamDomain:
    """One registered team domain.

    :param env_id: the versioned id, e.g. ``"MAHalfCheetah-v0"``.
    :param base_env_id: the single-agent env it is built on, e.g. ``"HalfCheetah-v5"``.
    :param human_dims: joint-action indices controlled by the human.
    :param agent_dims: joint-action indices controlled by the AI agent.
    :param oracles: names of the shipped human oracles; the first is the default human
        (Specified Orchestration), all of them together are the Human Flexibility set.
    :param actuator_names: name of each joint-action dimension in the base env's order
        (MuJoCo: the joint each actuator drives); for docs, and checked against the XML by
        the tests.
    :param max_episode_steps: the episode limit.
    :param family: ``"mujoco"`` or ``"highway"``; selects the PbRL defaults (Table 6).
    :param base_kwargs: keyword arguments for the base env's ``gym.make``.
    :param description: the task in one sentence, for a person who labels segments (the web
        teacher's page shows it).
    """

    env_id: str
    base_env_id: str
    human_dims: tuple[int, ...]
    agent_dims: tuple[int, ...]
    oracles: tuple[str, ...]
    actuator_names: tuple[str, ...] = ()
    max_episode_steps: int = 1000
    family: str = "mujoco"
    base_kwargs: dict[str, Any] = field(default_factory=dict)
    description: str = ""

    def part_names(self, dims: Sequence[int]) -> list[str]:
        """Actuator names of some joint-action indices, e.g. of ``human_dims``."""
        return [self.actuator_names[i] for i in dims] if self.actuator_names else [str(i) for i in dims]


DOMAINS: dict[str, TeamDomain] = {}


def register_domain(domain: TeamDomain) -> None:
    """Add a domain to :data:`DOMAINS` and register it with Gymnasium."""
    DOMAINS[domain.env_id] = domain
    gym.register(
        id=domain.env_id,
        entry_point="sb3_teampref.envs.registry:make_team_env",
        kwargs={"domain": domain.env_id},
        max_episode_steps=domain.max_episode_steps,
    )


def domain_human_policies(
    env_id: str, human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None
) -> HumanPolicySpec | Sequence[HumanPolicySpec]:
    """Resolve a domain's human policy argument.

    :param env_id: a registered team env id.
    :param human_policies: ``None`` (the first shipped oracle: Specified Orchestration),
        :data:`FLEXIBLE` (all shipped oracles: Human Flexibility), or the user's own policy or
        list of policies, returned as given.
    :raises ValueError: for :data:`FLEXIBLE` on a domain that ships a single oracle.
    """
    domain = DOMAINS[env_id]
    if human_policies is None:
        return list(domain.oracles[:1])
    if isinstance(human_policies, str) and human_policies == FLEXIBLE:
        if len(domain.oracles) < 2:
            raise ValueError(
                f"{env_id} ships a single human oracle {list(domain.oracles)}, so it has no "
                f"human_policies={FLEXIBLE!r} set; pass your own list of human policies instead"
            )
        return list(domain.oracles)
    return human_policies


@functools.cache
def _base_env_kwargs(base_env_id: str) -> frozenset[str] | None:
    """Keyword arguments a base env's constructor takes; ``None`` when its signature is open.

    Follows ``**kwargs`` up the class hierarchy (``HalfCheetahEnv`` -> ``MujocoEnv``) until a
    constructor without ``**kwargs`` closes the set.
    """
    entry_point = gym.spec(base_env_id).entry_point
    creator = load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    if isinstance(creator, type):  # a class: its constructor, then its bases' while **kwargs passes on
        functions = [vars(c)["__init__"] for c in creator.__mro__ if "__init__" in vars(c) and c is not object]
    else:
        functions = [creator]
    names: set[str] = set()
    for function in functions:
        parameters = [p for p in inspect.signature(function).parameters.values() if p.name != "self"]
        names.update(p.name for p in parameters if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
        if not any(p.kind is p.VAR_KEYWORD for p in parameters):
            return frozenset(names)
    return None


def check_team_env_kwargs(env_id: str, env_kwargs: Mapping[str, Any], gym_make: bool = True) -> None:
    """Raise a ``TypeError`` naming any keyword a registered team env does not take.

    A team env takes :func:`make_team_env`'s ``human_policies``, ``access_budget`` and
    ``human_after_budget``, its base
    env's constructor arguments (``render_mode``, ``ctrl_cost_weight``, ...) and, through
    ``gym.make``, ``max_episode_steps`` and ``disable_env_checker``.

    :param env_id: a registered team env id, e.g. ``"MAHalfCheetah-v0"``.
    :param env_kwargs: the keyword arguments to check.
    :param gym_make: whether the keywords go through ``gym.make`` (else straight to
        :func:`make_team_env`).
    :raises TypeError: for an unknown keyword, with the closest known one.
    """
    domain = DOMAINS[env_id]
    base = _base_env_kwargs(domain.base_env_id)
    known = {"human_policies", "access_budget", "human_after_budget", *domain.base_kwargs, *(base or ())}
    if gym_make:
        known |= {"max_episode_steps", "disable_env_checker"}
    for key in env_kwargs:
        if key in known:
            continue
        close = difflib.get_close_matches(key, sorted(known), n=1)
        if base is None and not close:
            continue  # an open base signature: only a near miss is surely a typo
        hint = f"; did you mean {close[0]!r}?" if close else f"; it takes {sorted(known)}"
        raise TypeError(f"{env_id} got an unknown env keyword argument {key!r}{hint}")


def make_team_env(
    domain: str,
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
    access_budget: float = 1.0,
    human_after_budget: str = "random",
    **base_kwargs: Any,
) -> TeamEnv:
    """Build a registered domain's :class:`TeamEnv` (the Gymnasium entry point).

    :param domain: a registered id such as ``"MAHalfCheetah-v0"``.
    :param human_policies: human policies; default: the domain's first shipped oracle;
        ``"flexible"``: all its shipped oracles, one drawn per episode.
    :param access_budget: the access budget ``H_B`` in ``[0, 1]``.
    :param human_after_budget: who acts for the human once the budget is spent: ``"random"``
        (the paper) or ``"bc"`` (a behaviour-cloned model that ``TeamPbrlSAC`` fits).
    :param base_kwargs: passed to ``gym.make`` of the base env (e.g. ``render_mode``).
    """
    spec = DOMAINS[domain]
    check_team_env_kwargs(domain, base_kwargs, gym_make=False)
    try:
        check_human_after_budget(human_after_budget, access_budget)
    except ValueError as error:  # before the base env is built
        raise ValueError(f"{domain}: {error}") from None
    defaults = spec.base_kwargs
    if {"camera_id", "camera_name"} & set(base_kwargs):  # the user's camera, not the domain's
        defaults = {k: v for k, v in defaults.items() if k not in ("camera_id", "camera_name")}
    # The registration adds the TimeLimit, so the base env is taken unwrapped.
    base = gym.make(spec.base_env_id, **{**defaults, **base_kwargs}).unwrapped
    try:
        return TeamEnv(
            base,
            human_dims=spec.human_dims,
            agent_dims=spec.agent_dims,
            human_policies=domain_human_policies(domain, human_policies),
            access_budget=access_budget,
            human_after_budget=human_after_budget,
        )
    except ValueError as error:  # e.g. a human policy of another env: say which team env
        base.close()
        raise ValueError(f"{domain}: {error}") from error
    except Exception:
        base.close()
        raise


_TEAM_ENV_ARGUMENTS = list(inspect.signature(TeamEnv.__init__).parameters)
#: The env kwargs of a team's human side: TeamEnv's arguments after the base env and the action
#: split (``human_policies``, ``access_budget``, ``human_after_budget``). A condition sets them
#: (:data:`~sb3_teampref.envs.conditions.CONDITION_KWARGS`); a single-agent team refuses them.
HUMAN_ENV_KWARGS: tuple[str, ...] = tuple(_TEAM_ENV_ARGUMENTS[_TEAM_ENV_ARGUMENTS.index("agent_dims") + 1 :])


def is_single_agent_id(env_id: str) -> bool:
    """Whether ``env_id`` is a registered Gymnasium id that is no team domain: a single-agent team."""
    return env_id not in DOMAINS and env_id in gym.registry


def env_family(env_id: str) -> str:
    """The domain family whose PbRL defaults an env takes: a domain's, ``"mujoco"`` for a single agent."""
    return DOMAINS[env_id].family if env_id in DOMAINS else "mujoco"


def make_env(env_id: str, **kwargs: Any) -> gym.Env:
    """A team env by id: ``gym.make`` of a registered team domain; for any other Gymnasium id
    (``"HalfCheetah-v5"``) the single-agent team ``TeamEnv(gym.make(env_id, **kwargs))``.

    :param env_id: a registered id.
    :param kwargs: ``gym.make`` kwargs. A single-agent team takes its base env's; of the human
        settings only the defaults pass (``access_budget=1``, ``human_after_budget="random"``).
    :raises ValueError: naming a human setting given to a single-agent team, before any env is built.
    """
    if env_id in DOMAINS:
        return gym.make(env_id, **kwargs)
    human = {key: kwargs.pop(key) for key in HUMAN_ENV_KWARGS if key in kwargs}
    check_no_human_settings(**human, where=env_id)
    return TeamEnv(gym.make(env_id, **kwargs))


def team_env_ids() -> list[str]:
    """All registered team env ids."""
    return sorted(DOMAINS)


def resolve_env_id(env_id: str) -> str:
    """Turn ``"MAHalfCheetah"`` or ``"MAHalfCheetah-v0"`` into a registered versioned id.

    A short id resolves to its highest registered version. Unknown ids raise a ``ValueError``
    that names the id and lists the team envs.
    """
    if env_id in gym.registry:
        return env_id
    versions = [k for k in gym.registry if k.rsplit("-v", 1)[0] == env_id and k.rsplit("-v", 1)[-1].isdigit()]
    if versions:
        return max(versions, key=lambda k: int(k.rsplit("-v", 1)[1]))
    raise ValueError(f"Unknown env id {env_id!r}. sb3_teampref registers: {team_env_ids()}")


# Paper, Table 4. Indices follow the actuator order of Gymnasium's v5 XML files.
for _domain in (
    TeamDomain(
        env_id="MAHalfCheetah-v0",
        base_env_id="HalfCheetah-v5",
        human_dims=(3, 4, 5),  # front leg
        agent_dims=(0, 1, 2),  # back leg
        oracles=("halfcheetah_seed0", "halfcheetah_seed1", "halfcheetah_seed2"),
        actuator_names=("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"),
        base_kwargs=dict(TRACKING_CAMERA),
        description="Run forward (to the right) as fast as possible: the human moves the front leg, the AI the back leg.",
    ),
    TeamDomain(
        env_id="MAHopper-v0",
        base_env_id="Hopper-v5",
        human_dims=(0,),  # thigh
        agent_dims=(1, 2),  # leg, foot
        oracles=("hopper_seed0",),
        actuator_names=("thigh_joint", "leg_joint", "foot_joint"),
        base_kwargs=dict(TRACKING_CAMERA),
        description="Hop forward (to the right) as fast as possible without falling: "
        "the human moves the thigh, the AI leg and foot.",
    ),
    TeamDomain(
        env_id="MAWalker-v0",
        base_env_id="Walker2d-v5",
        human_dims=(0, 1, 2),  # right leg
        agent_dims=(3, 4, 5),  # left leg
        oracles=("walker2d_seed0",),
        actuator_names=("thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint", "foot_left_joint"),
        base_kwargs=dict(TRACKING_CAMERA),
        description="Walk forward (to the right) as fast as possible without falling: "
        "the human moves the right leg, the AI the left.",
    ),
    TeamDomain(
        env_id="MAAnt-v0",
        base_env_id="Ant-v5",
        human_dims=(0, 1, 2, 3),  # right-back leg (hip_4, ankle_4), front-left leg (hip_1, ankle_1)
        agent_dims=(4, 5, 6, 7),  # front-right leg (hip_2, ankle_2), back leg (hip_3, ankle_3)
        oracles=("ant_seed0",),
        actuator_names=("hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3"),
        base_kwargs=dict(TRACKING_CAMERA),
        description="Walk forward (to the right) as fast as possible without flipping: "
        "the human moves two legs, the AI the other two.",
    ),
    TeamDomain(
        env_id="MASwimmer-v0",
        base_env_id="Swimmer-v5",
        human_dims=(0,),  # first rotor
        agent_dims=(1,),  # second rotor
        oracles=("swimmer_seed0",),
        actuator_names=("motor1_rot", "motor2_rot"),
        base_kwargs=dict(TRACKING_CAMERA),
        description="Swim forward (to the right) as fast as possible: the human turns the first joint, the AI the second.",
    ),
):
    register_domain(_domain)

# MA Highway (section 6.1, appendix C.1): base envs on highway-env, joint action
# [human acceleration, human steering, AI acceleration, AI steering].
_HIGHWAY_TASKS = {
    lane: f"The AI car (purple) overtakes the human car (orange) through the {via} lane, then merges back in front of it "
    "in its lane, without crashing."
    for lane, via in (("Right", "bottom"), ("Left", "top"), ("Middle", "top"))
}
#: Each task's humans: the human halves of centralised SAC experts (appendix A); Right's three
#: are its Human Flexibility set. The scripted IDM drivers (``sb3_teampref.humans.drivers``) are
#: named alternatives everywhere.
_HIGHWAY_HUMANS = {
    "Right": ("highwayovertakeright_seed0", "highwayovertakeright_seed1", "highwayovertakeright_seed2"),
    "Left": ("highwayovertakeleft_seed0",),
    "Middle": ("highwayovertakemiddle_seed0",),
}
for _scenario in ("Right", "Left", "Middle"):
    gym.register(
        id=f"sb3_teampref/HighwayOvertake{_scenario}-v0",
        entry_point="sb3_teampref.envs.highway:TeamHighwayEnv",
        kwargs={"scenario": _scenario.lower()},
    )
    register_domain(
        TeamDomain(
            env_id=f"MAHighway{_scenario}-v0",
            base_env_id=f"sb3_teampref/HighwayOvertake{_scenario}-v0",
            human_dims=(0, 1),  # the human car
            agent_dims=(2, 3),  # the AI car
            oracles=_HIGHWAY_HUMANS[_scenario],
            actuator_names=("human_acceleration", "human_steering", "ai_acceleration", "ai_steering"),
            max_episode_steps=150,  # 30 s at 5 Hz
            family="highway",
            description=_HIGHWAY_TASKS[_scenario],
        )
    )

# The team cooperation study's kitchen (paper, section "Team Cooperation Human Subject Study"):
# a two-agent grid game of its own, not one of the eight PbRL domains, so not in DOMAINS.
gym.register(
    id="TeamKitchen-v0",
    entry_point="sb3_teampref.envs.kitchen.env:TeamKitchenEnv",
    max_episode_steps=200,
)
