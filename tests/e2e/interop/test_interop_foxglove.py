"""examples/foxglove-layout.json: valid JSON, a well-formed Foxglove layout (every panel placed
once), and every topic, field and frame it names exists in a real run's MCAP."""
import json
import re
from pathlib import Path

from mcap.reader import make_reader

LAYOUT = Path(__file__).resolve().parents[3] / "examples" / "foxglove-layout.json"


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _first_messages(path):
    """{topic: first message (decoded JSON)} and every frame id on /tf."""
    first, frames = {}, set()
    with open(path, "rb") as fh:
        for _, channel, msg in make_reader(fh).iter_messages():
            data = json.loads(msg.data)
            first.setdefault(channel.topic, data)
            if channel.topic == "/tf":
                frames |= {data["parent_frame_id"], data["child_frame_id"]}
    return first, frames


def _resolve(message, field_path):
    """Follow a Foxglove message path like `torque_B[2]` or `a.b` into a decoded message."""
    value = message
    for name, index in re.findall(r"\.?([A-Za-z_]\w*)(?:\[(\d+)\])?", field_path):
        value = value[name]
        if index:
            value = value[int(index)]
    return value


def test_layout_is_well_formed():
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    assert {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"} <= set(layout)
    placed = _leaves(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"])                   # every panel once, no dangling id
    assert all(re.fullmatch(r"[A-Za-z0-9]+![\w-]+", pid) for pid in placed)  # "<PanelType>!<id>"
    kinds = {pid.split("!")[0] for pid in placed}
    assert kinds == {"3D", "Plot"}


def test_layout_names_topics_fields_and_frames_of_a_real_run(paper_run):
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    first, frames = _first_messages(paper_run[0])
    three_d = layout["configById"]["3D!swarm"]
    assert set(three_d["topics"]) == {"/tf"} and "/tf" in first
    wanted = {key.split(":", 1)[1] for key in three_d["transforms"]}
    assert wanted == frames == {"world", "reference", "sat1", "sat2", "sat3", "sat4"}
    assert three_d["followTf"] in frames
    plotted = []
    for pid, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            topic, field = re.fullmatch(r"(/[\w/]+)\.(.+)", p["value"]).groups()
            assert topic in first, (pid, topic)
            assert isinstance(_resolve(first[topic], field), (int, float)), (pid, p["value"])
            plotted.append(p["value"])
    for k in range(1, 5):
        assert f"/sat/sat{k}/state.theta_err_deg" in plotted
        assert {f"/sat/sat{k}/state.torque_B[{i}]" for i in range(3)} <= set(plotted)
