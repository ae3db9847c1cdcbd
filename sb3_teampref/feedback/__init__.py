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
from sb3_teampref.feedback.teachers import (
    TEACHER_NAMES,
    TEACHERS,
    CallableTeacher,
    OracleTeacher,
    ScriptedTeacher,
    Teacher,
    make_teacher,
)
from sb3_teampref.feedback.web import WebTeacher, read_journal

__all__ = [
    "QUERY_SAMPLERS",
    "TEACHERS",
    "TEACHER_NAMES",
    "CallableTeacher",
    "DisagreementSampler",
    "EntropySampler",
    "KCenterSampler",
    "OracleTeacher",
    "QuerySampler",
    "ScriptedTeacher",
    "Teacher",
    "UniformSampler",
    "WebTeacher",
    "k_center_greedy",
    "make_query_sampler",
    "make_teacher",
    "read_journal",
]
