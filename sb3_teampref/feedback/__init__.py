from sb3_teampref.feedback.query_samplers import (
    QUERY_SAMPLERS,
    DisagreementSampler,
    EntropySampler,
    KCenterSampler,
    QuerySampler,
    UniformSampler,
    k_center_greedy,
    make_query_sampler,
)
from sb3_teampref.feedback.teachers import TEACHERS, CallableTeacher, OracleTeacher, ScriptedTeacher, Teacher, make_teacher

__all__ = [
    "QUERY_SAMPLERS",
    "TEACHERS",
    "CallableTeacher",
    "DisagreementSampler",
    "EntropySampler",
    "KCenterSampler",
    "OracleTeacher",
    "QuerySampler",
    "ScriptedTeacher",
    "Teacher",
    "UniformSampler",
    "k_center_greedy",
    "make_query_sampler",
    "make_teacher",
]
