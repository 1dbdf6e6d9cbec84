"""A logged step's channels and its one %-template (McapRecorder): the messages of a step in
their order, one line each, every value a ``%s``. The order of the values in it (write_step's,
values.step_values', gathered.StepGather's): per satellite its state's 22 floats; sigma_RN and
omega_RN_R; /pairs; per link delay_s, weight, active, clamped, lost, held; per /tf frame (the
satellites, then the reference) sec, nsec and the quaternion's x, y, z, w; the extras' fields."""
import json

from . import schemas as S


def _vec3(name: str) -> dict:
    return {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3,
            "description": name}


def _numf(name: str) -> dict:
    return {"type": ["number", "null"], "description": name}


def _jstr(text: str) -> str:
    """A JSON string literal, escaped for use inside a %-template."""
    return json.dumps(text).replace("%", "%%")


def _state_template() -> str:
    vec = "[%s,%s,%s]"
    return ('{"sigma_BN":' + vec + ',"omega_BN_B":' + vec + ',"sigma_BR":' + vec
            + ',"omega_BR_B":' + vec + ',"theta_err_deg":%s,"torque_cmd_B":' + vec
            + ',"torque_B":' + vec + ',"s":' + vec + '}')


def _tf_template(child: str, xyz) -> str:
    x, y, z = (repr(float(v)) for v in xyz)
    return ('{"timestamp":{"sec":%s,"nsec":%s},"parent_frame_id":"world","child_frame_id":'
            + _jstr(child) + ',"translation":{"x":' + x + ',"y":' + y + ',"z":' + z
            + '},"rotation":{"x":%s,"y":%s,"z":%s,"w":%s}}')


def register(w, satellites, links, pair_names, components, xyz):
    """Register the log's schemas and channels on the mcap Writer ``w``; returns the channel of
    each message of a step, in order, and the step's template (bytes). ``xyz``: the satellites'
    /tf translations."""
    enc, msg = S.SCHEMA_ENCODING, S.MESSAGE_ENCODING
    sid_state = w.register_schema(S.STATE_SCHEMA_NAME, enc, S.encode(S.STATE_SCHEMA))
    sid_ref = w.register_schema(S.REFERENCE_SCHEMA_NAME, enc, S.encode(S.REFERENCE_SCHEMA))
    sid_pairs = w.register_schema(S.PAIRS_SCHEMA_NAME, enc, S.encode(S.pairs_schema(pair_names)))
    sid_link = w.register_schema(S.LINK_SCHEMA_NAME, enc, S.encode(S.LINK_SCHEMA))
    sid_tf = w.register_schema(S.TF_SCHEMA_NAME, enc, S.encode(S.TF_SCHEMA))

    cids, parts = [], []
    for name in satellites:
        cids.append(w.register_channel(f"/sat/{name}/state", msg, sid_state))
        parts.append(_state_template())
    cids.append(w.register_channel("/reference", msg, sid_ref))
    parts.append('{"sigma_RN":[%s,%s,%s],"omega_RN_R":[%s,%s,%s]}')
    cids.append(w.register_channel("/pairs", msg, sid_pairs))
    parts.append('{"theta_ij_deg":{' + ",".join(_jstr(p) + ":%s" for p in pair_names) + "}}")
    for a, b in links:
        cids.append(w.register_channel(f"/link/{a}/{b}", msg, sid_link))
        parts.append('{"delay_s":%s,"weight":%s,"active":%s,"clamped":%s,"lost":%s,"held":%s}')
    tf_cid = w.register_channel("/tf", msg, sid_tf)
    for name, pos in zip(satellites, xyz):
        cids.append(tf_cid)
        parts.append(_tf_template(name, pos))
    cids.append(tf_cid)
    parts.append(_tf_template("reference", (0.0, 0.0, 0.0)))
    for topic, fields in components:   # extra components (e.g. /sat/sat1/wheels)
        props = {b: (_vec3 if n == 3 else _numf)(b) for b, n in fields}
        sid = w.register_schema(f"swarm_fmu.Component{topic.replace('/', '.')}", enc,
                                S.encode({"title": topic, "type": "object", "properties": props}))
        cids.append(w.register_channel(topic, msg, sid))
        parts.append("{" + ",".join(_jstr(b) + ":" + ("[" + ",".join(["%s"] * n) + "]" if n > 1 else "%s")
                                    for b, n in fields) + "}")
    # One template for the whole step, every value a %s; JSON text never holds a raw newline.
    return cids, "\n".join(parts).encode()


def pieces(template: bytes) -> list[list[bytes]]:
    """The template's messages (its lines), each as the literal pieces around its values (one
    more than its %s), with %% read as %."""
    out = []
    for line in template.split(b"\n"):
        if b"%%" not in line:          # most lines: one split in C (a ring of 256: 16 -> 1 ms)
            parts = line.split(b"%s")
            if line.count(b"%") != len(parts) - 1:
                _line_pieces(line)     # a % that is not %s: raises, naming the code
            out.append(parts)
        else:
            out.append(_line_pieces(line))
    return out


def _line_pieces(line: bytes) -> list[bytes]:
    """pieces() of one line, read byte by byte: %s splits, %% is %, any other % is an error."""
    parts, lit, k = [], bytearray(), 0
    while k < len(line):
        at = line.find(b"%", k)
        if at < 0:
            lit += line[k:]
            break
        lit += line[k:at]
        code = line[at + 1:at + 2]
        if code == b"s":
            parts.append(bytes(lit))
            lit = bytearray()
        elif code == b"%":
            lit += b"%"
        else:
            raise ValueError(f"template: %{code.decode(errors='replace')} is not %s or %%")
        k = at + 2
    parts.append(bytes(lit))
    return parts
