"""JSON-Schema definitions of the swarm-fmu MCAP topics (schema encoding "jsonschema").

Every message is JSON (message encoding "json"). Floats are written with Python's shortest
round-trip repr, so they read back bit-exactly; a non-finite value (nan, inf) is written as
``null`` so that the file stays valid JSON for Foxglove. See docs/mcap-format.md.
"""
import json

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

STATE_SCHEMA_NAME = "swarm_fmu.SatelliteState"
REFERENCE_SCHEMA_NAME = "swarm_fmu.Reference"
PAIRS_SCHEMA_NAME = "swarm_fmu.Pairs"
LINK_SCHEMA_NAME = "swarm_fmu.Link"
TF_SCHEMA_NAME = "foxglove.FrameTransform"  # exactly this, or Foxglove's 3D panel ignores it

_NUMBER = {"type": ["number", "null"]}  # null = a non-finite value


def _num(description: str) -> dict:
    return {**_NUMBER, "description": description}


def _vec3(description: str) -> dict:
    return {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3,
            "description": description}


def _obj(title: str, description: str, properties: dict) -> dict:
    return {"title": title, "description": description, "type": "object",
            "properties": properties, "required": list(properties)}


STATE_FIELDS = ("sigma_BN", "omega_BN_B", "sigma_BR", "omega_BR_B", "theta_err_deg",
                "torque_cmd_B", "torque_B", "s")

STATE_SCHEMA = _obj(STATE_SCHEMA_NAME, "Attitude state, tracking error and control of one satellite", {
    "sigma_BN": _vec3("MRP of body frame B relative to inertial frame N (Schaub convention, N->B)"),
    "omega_BN_B": _vec3("angular velocity of B relative to N, in B components, rad/s"),
    "sigma_BR": _vec3("error MRP of B relative to the reference frame R"),
    "omega_BR_B": _vec3("angular velocity error of B relative to R, in B components, rad/s"),
    "theta_err_deg": _num("principal rotation angle of sigma_BR, degrees"),
    "torque_cmd_B": _vec3("commanded control torque before saturation, B components, N m"),
    "torque_B": _vec3("control torque applied by the actuators, B components, N m: the command after"
                      " saturation, or what a faulty actuator delivers instead (stuck, biased)"),
    "s": _vec3("sliding variable, rad/s"),
})

REFERENCE_SCHEMA = _obj(REFERENCE_SCHEMA_NAME, "Common reference attitude", {
    "sigma_RN": _vec3("MRP of reference frame R relative to N"),
    "omega_RN_R": _vec3("angular velocity of R relative to N, in R components, rad/s"),
})

LINK_SCHEMA = _obj(LINK_SCHEMA_NAME, "One directed communication link <from> -> <to>", {
    "delay_s": _num("communication delay in force, s (jitter added, then clamped)"),
    "weight": _num("coupling weight k_j in force (as the scenario gives it; faults do not change it)"),
    "active": {"type": "boolean", "description": "k_j != 0 and this step's sample arrived: the receiver uses s_j(t - T)"},
    "clamped": {"type": "boolean", "description": "the delay (with jitter) was negative and was clamped to 0"},
    "lost": {"type": "boolean", "description": "a fault (drop-out, packet loss, silent sender) stopped this step's sample"},
    "held": {"type": "boolean", "description": "the receiver uses the last value it received on the link instead"},
})


def pairs_schema(pair_names) -> dict:
    """Schema of /pairs for the given pair names ("<i>-<j>", i < j in satellite order)."""
    return _obj(PAIRS_SCHEMA_NAME, "Relative attitude between satellite pairs", {
        "theta_ij_deg": {
            "type": "object",
            "description": "principal rotation angle between the bodies of satellites i and j, degrees",
            "properties": {name: _NUMBER for name in pair_names},
            "required": list(pair_names),
        },
    })


_TIME = {"type": "object", "title": "time", "description": "Timestamp of transform",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
         "required": ["sec", "nsec"]}


def _xyz(keys, title, description):
    return {"title": title, "description": description, "type": "object",
            "properties": {k: {"type": "number"} for k in keys}, "required": list(keys)}


# Same structure as Foxglove's published JSON schema for foxglove.FrameTransform.
TF_SCHEMA = _obj(TF_SCHEMA_NAME, "Pose of a child frame in a parent frame", {
    "timestamp": _TIME,
    "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
    "child_frame_id": {"type": "string", "description": "Name of the child frame"},
    "translation": _xyz("xyz", "foxglove.Vector3", "position of the child origin in the parent frame, m"),
    "rotation": _xyz("xyzw", "foxglove.Quaternion",
                     "orientation of the child frame in the parent frame (Hamilton, active, scalar last)"),
})


def encode(schema: dict) -> bytes:
    """Schema bytes as stored in the MCAP Schema record."""
    return json.dumps(schema, separators=(",", ":")).encode()
