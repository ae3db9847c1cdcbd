from sb3_teampref.humans.policies import (
    ORACLE_DIR,
    CallableHuman,
    HumanPolicy,
    HumanPolicySpec,
    MLPActorHuman,
    SB3PolicyHuman,
    export_sac_actor,
    make_human_policy,
    oracle_path,
    oracle_provenance,
)

__all__ = [
    "ORACLE_DIR",
    "CallableHuman",
    "HumanPolicy",
    "HumanPolicySpec",
    "MLPActorHuman",
    "SB3PolicyHuman",
    "export_sac_actor",
    "make_human_policy",
    "oracle_path",
    "oracle_provenance",
]
