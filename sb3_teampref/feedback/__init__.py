from sb3_teampref.feedback.query_samplers import (
    QUERY_SAMPLERS,
    DisagreementSampler,
    QuerySampler,
    UniformSampler,
    make_query_sampler,
)
from sb3_teampref.feedback.teachers import TEACHERS, OracleTeacher, Teacher, make_teacher

__all__ = [
    "QUERY_SAMPLERS",
    "TEACHERS",
    "DisagreementSampler",
    "OracleTeacher",
    "QuerySampler",
    "Teacher",
    "UniformSampler",
    "make_query_sampler",
    "make_teacher",
]
