"""PX4-style parameters: declarative tables, validated stores, atomic files, the MAVLink protocol."""

from panodock.params.spec import ParamError, ParamSpec, ParamTable
from panodock.params.store import LoadReport, ParamStore, atomic_write_text

__all__ = ["ParamError", "ParamSpec", "ParamTable", "ParamStore", "LoadReport", "atomic_write_text"]
