"""The HTTP API's pydantic models: the request body is validated by them (so the OpenAPI
document and the behaviour have one source) and every answer is described by one.

The request models depend on the server's :class:`~cpscene.service.config.Limits` (the
largest time limit is an option), so :func:`request_model` builds them per server.
Semantic checks that need the data layer (a house's geometry, a prepared problem, a
formulation, an image header) follow in :mod:`cpscene.service.request`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from cpscene.limits import SEED_MAX
from cpscene.service.config import Limits

_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
_OPEN = ConfigDict(extra="allow")


class StyleBody(BaseModel):
    """Exactly one key."""

    model_config = _STRICT
    sample: str | None = Field(None, description="a scikit-image sample photo, e.g. 'coffee'",
                               pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
    image_base64: str | None = Field(
        None, description="an image file, base64 (PNG, JPEG, WebP, TIFF or BMP)", min_length=1)
    palette: list[list[float]] | None = Field(
        None, description="explicit [r, g, b] colours, 0-255", min_length=1)
    path: str | None = Field(None, description="an image under the server's --style-root",
                             min_length=1)

    @model_validator(mode="after")
    def _one(self) -> StyleBody:
        given = [k for k in ("sample", "image_base64", "palette", "path") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("expected exactly one of sample, image_base64, palette, path")
        return self


# --------------------------------------------------------------------------- house schemas
# The house is validated by :func:`cpscene.house.parse_house` (the data layer: JSON paths,
# geometry, overlaps); these models only describe its two schemas in the OpenAPI document.
# tests/test_service_openapi.py checks that the bodies the server accepts validate against it.
class CpsceneRoom(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str
    labels: list[str] = Field(min_length=1, description="room types, e.g. bedroom, kitchen")
    polygon: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        min_length=3, description="[x, y] points in metres, a simple polygon")
    style: str | None = Field(None, description="an image under --style-root or sample:NAME")
    required: list[str] | None = None
    forbidden: list[str] | None = None


Segment = Annotated[list[Annotated[list[float], Field(min_length=2, max_length=2)]], Field(min_length=2, max_length=2)]


class CpsceneDoor(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str
    rooms: list[str] = Field(min_length=1, max_length=2, description="the one or two rooms the door joins")
    segment: Segment = Field(description="[[x0, y0], [x1, y1]] on the rooms' boundary, metres")
    swing: str | None = Field(None, description="the room the leaf opens into (default the first); null: no leaf")


class CpsceneWindow(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str
    room: str
    segment: Segment = Field(description="[[x0, y0], [x1, y1]] on the room's boundary, metres")
    sill: float | None = Field(None, ge=0, description="height of the sill (m, default 0.9)")
    height: float | None = Field(None, ge=0, description="height of the window (m, default 1.2)")


class CpsceneHouse(BaseModel):
    """The cpscene house schema (docs/house.md)."""

    model_config = ConfigDict(extra="forbid")
    name: str
    style: str | None = None
    rooms: list[CpsceneRoom] = Field(min_length=1)
    doors: list[CpsceneDoor] | None = None
    windows: list[CpsceneWindow] | None = None


class ThorPoint(BaseModel):
    model_config = ConfigDict(extra="allow")
    x: float
    y: float | None = None
    z: float


class ThorRoom(BaseModel):
    model_config = ConfigDict(extra="allow")
    id: str | int
    roomType: str  # noqa: N815 - the AI2-THOR key
    floorPolygon: list[ThorPoint] = Field(min_length=3)  # noqa: N815


class ThorHouse(BaseModel):
    """AI2-THOR / ProcTHOR house JSON (its other keys are allowed and ignored)."""

    model_config = ConfigDict(extra="allow")
    rooms: list[ThorRoom] = Field(min_length=1)


def component_schemas(body_model: type[BaseModel]) -> dict[str, Any]:
    """The OpenAPI components of the request: ``SolveBody`` (with ``house`` described by the
    two house schemas), its parts, and ``CpsceneHouse`` / ``ThorHouse``."""
    ref = "#/components/schemas/{model}"
    out: dict[str, Any] = {}
    for model in (body_model, CpsceneHouse, ThorHouse):
        schema = model.model_json_schema(ref_template=ref)
        out.update(schema.pop("$defs", {}))
        out[model.__name__] = schema
    house = out["SolveBody"]["properties"]["house"]
    house.pop("anyOf", None)
    house["anyOf"] = [{"$ref": ref.format(model="CpsceneHouse")},
                      {"$ref": ref.format(model="ThorHouse")}, {"type": "null"}]
    return out


def request_model(lim: Limits) -> type[BaseModel]:
    """The ``POST /v1/solves`` body model under the server's limits."""

    class LimitsBody(BaseModel):
        """The keys of ``cpscene.solve.SolveParams``."""

        model_config = _STRICT
        mode: Literal["sequential", "joint", "instances", "lists"] | None = None
        time_limit_s: float | None = Field(
            None, gt=0, le=lim.max_time_limit_s, description="seconds; default 20")
        det_time_limit: float | None = Field(None, gt=0, description="CP-SAT deterministic time")
        rel_gap: float | None = Field(None, ge=0)
        abs_gap: float | None = Field(None, ge=0)
        workers: int | None = Field(None, ge=1, le=lim.max_solver_workers,
                                    description="CP-SAT search workers of this solve")
        seed: int | None = Field(None, ge=0, le=SEED_MAX)
        deterministic: bool | None = None
        hint: bool | None = None
        presolve: bool | None = None
        log: bool | None = None

    class SolveBody(BaseModel):
        """Exactly one of house / problem; style, formulation and limits are optional."""

        model_config = _STRICT
        house: dict[str, Any] | None = Field(
            None, description="a house: the cpscene schema (docs/house.md) or AI2-THOR house JSON; "
            f"at most {lim.max_rooms} rooms")
        problem: dict[str, Any] | None = Field(
            None, description="a prepared Problem (Problem.to_json_dict); unknown keys are refused")
        style: StyleBody | None = None
        formulation: str | dict[str, Any] | None = Field(
            None, description="a formulation name (formulations/) or a formulation table")
        limits: LimitsBody | None = None

        @model_validator(mode="after")
        def _exactly_one(self) -> SolveBody:
            if (self.house is None) == (self.problem is None):
                raise ValueError("give exactly one of 'house' or 'problem'")
            return self

    LimitsBody.__name__ = LimitsBody.__qualname__ = "LimitsBody"
    SolveBody.__name__ = SolveBody.__qualname__ = "SolveBody"
    return SolveBody


# --------------------------------------------------------------------------- answers
class ErrorBody(BaseModel):
    """Every error answer (4xx, 5xx)."""

    error: str = Field(description="a stable code, see docs/service.md")
    detail: str = Field(description="what is wrong and where (a JSON path when there is one)")
    error_id: str | None = Field(None, description="for internal errors: the id in the server log")


class JobCreated(BaseModel):
    id: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    created_at: str
    request_hash: str


class Progress(BaseModel):
    incumbents: int
    best_g_exact: float | None
    certified_lower_bound: float | None
    gap_abs: float | None
    gap_rel: float | None
    elapsed_s: float | None


class Links(BaseModel):
    self: str
    events: str
    cancel: str
    plan_svg: str
    plan_png: str
    scene_json: str
    scene_glb: str


class AttemptEnd(BaseModel):
    attempt: int
    reason: str
    at: str


class JobView(BaseModel):
    model_config = _OPEN
    id: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    created_at: str
    started_at: str | None
    finished_at: str | None
    request_hash: str
    attempts: int
    resumed: int
    cancel_requested: bool
    attempt_log: list[AttemptEnd] = Field(description="interrupted attempts and why")
    progress: Progress
    links: Links
    error: str | None = None
    incumbent: dict[str, Any] | None = Field(None, description="the best verified incumbent")
    result: dict[str, Any] | None = Field(None, description="Result.to_json_dict() when finished")


class JobList(BaseModel):
    items: list[JobView]
    total: int
    limit: int
    offset: int
    next_offset: int | None


class Health(BaseModel):
    model_config = _OPEN
    status: Literal["ok", "unhealthy"]
    reasons: list[str]
    version: str
    engine: str | None
    workers: int
    in_flight: int
    draining: bool
    db_writable: bool
    last_tick_at: str | None
    jobs: dict[str, int]
    limits: dict[str, Any]


def first_error(exc: ValidationError) -> tuple[str, str]:
    """(JSON path, message) of the first fault pydantic found."""
    err = exc.errors()[0]
    loc = [p for p in err.get("loc", ()) if not (isinstance(p, str) and ("[" in p or p in (
        "str", "dict", "list", "int", "float", "bool")))]
    path = "$" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc)
    msg = str(err.get("msg", "invalid"))
    if err.get("type") == "extra_forbidden":
        msg = f"unknown key {loc[-1]!r}" if loc else "unknown key"
    elif msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return path, msg


__all__ = ["ErrorBody", "component_schemas", "Health", "JobCreated", "JobList", "JobView", "StyleBody", "first_error",
           "request_model"]
