"""A recorded run as static HTML: written, self-contained, holding the run.

The page embeds Meshcat's commands as base64 msgpack ``data:`` URLs; a small
msgpack reader below decodes them so the recorded animation can be compared
with the simulated joint angles.
"""

from __future__ import annotations

import base64
import html
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from blf_drake.outputs import animation
from blf_drake.scenario import PreparedScenario, load_scenario, parse_scenario, prepare

DURATION = 0.2
ARM_PATH = "/drake/visualizer/two_link_direct_drive"
_EMBEDDED = re.compile(r'"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"')


@pytest.fixture(scope="module")
def paper() -> PreparedScenario:
    return prepare(load_scenario("paper"))


@pytest.fixture(scope="module")
def recorded(paper, tmp_path_factory):
    path = tmp_path_factory.mktemp("animation") / "new_folder" / "paper_tan.html"
    recording = animation.record_run(paper, "tan", DURATION)
    written = recording.save(path)
    return recording, written


def _unpack(data: bytes, i: int = 0):
    """Decodes one msgpack value at ``data[i]``; returns it and the next index."""
    b = data[i]
    i += 1
    if b <= 0x7F or b >= 0xE0:
        return (b if b <= 0x7F else b - 0x100), i
    if b & 0xE0 == 0xA0:
        n = b & 0x1F
        return data[i : i + n].decode(), i + n
    if b & 0xF0 in (0x80, 0x90):
        return _sequence(data, i, b & 0x0F, is_map=b & 0xF0 == 0x80)
    if b in (0xC0, 0xC2, 0xC3):
        return {0xC0: None, 0xC2: False, 0xC3: True}[b], i
    numbers = {0xCA: ">f", 0xCB: ">d", 0xCC: ">B", 0xCD: ">H", 0xCE: ">I"}
    numbers |= {0xCF: ">Q", 0xD0: ">b", 0xD1: ">h", 0xD2: ">i", 0xD3: ">q"}
    if b in numbers:
        return struct.unpack_from(numbers[b], data, i)[0], i + struct.calcsize(
            numbers[b]
        )
    sized = {0xD9: ">B", 0xDA: ">H", 0xDB: ">I", 0xC4: ">B", 0xC5: ">H", 0xC6: ">I"}
    sized |= {0xDC: ">H", 0xDD: ">I", 0xDE: ">H", 0xDF: ">I"}
    if b not in sized:
        raise ValueError(f"msgpack type 0x{b:02x} not handled")
    n = struct.unpack_from(sized[b], data, i)[0]
    i += struct.calcsize(sized[b])
    if b <= 0xC6:  # bin
        return data[i : i + n], i + n
    if b <= 0xDB:  # str
        return data[i : i + n].decode(), i + n
    return _sequence(data, i, n, is_map=b >= 0xDE)


def _sequence(data: bytes, i: int, n: int, is_map: bool):
    items = []
    for _ in range(2 * n if is_map else n):
        item, i = _unpack(data, i)
        items.append(item)
    return (dict(zip(items[::2], items[1::2], strict=True)) if is_map else items), i


def _commands(page: str) -> list[bytes]:
    return [base64.b64decode(blob) for blob in _EMBEDDED.findall(page)]


def _animation(page: str) -> dict:
    """The clips of the page's one set_animation command, keyed by path."""
    (command,) = [_unpack(c)[0] for c in _commands(page) if b"set_animation" in c[:32]]
    return {a["path"]: a["clip"] for a in command["animations"]}


def test_page_is_written(recorded):
    recording, path = recorded
    assert path.is_file()
    page = path.read_text(encoding="utf-8")
    assert page == recording.html
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert page.rstrip().endswith("</html>")


def test_page_loads_nothing_from_outside(recorded):
    page = recorded[0].html
    # No element pulls in a file or URL: scripts and styles are inline.
    assert (
        re.findall(r"<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)\s*=", page) == []
    )
    assert "@import" not in page
    # What the page fetches at load are its own embedded commands.
    fetched = re.findall(r'fetch\("([^"]{0,40})', page)
    assert fetched and all(url.startswith("data:") for url in fetched)


def test_page_holds_the_arm_geometry(recorded):
    commands = [_unpack(c)[0] for c in _commands(recorded[0].html)]
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    for link in ("base", "link_1", "link_2"):
        assert any(p.startswith(f"{ARM_PATH}/{link}/") for p in objects), link


def test_animation_replays_the_simulated_joint_angles(recorded):
    """Each frame's link rotations about z are q1 and q1 + q2 at that time."""
    recording, _ = recorded
    result = recording.result
    clips = _animation(recording.html)
    for link, angle in (
        ("link_1", result.q[:, 0]),
        ("link_2", result.q[:, 0] + result.q[:, 1]),
    ):
        clip = clips[f"{ARM_PATH}/{link}"]
        (track,) = [t for t in clip["tracks"] if t["name"] == ".quaternion"]
        frames = np.array([key["time"] for key in track["keys"]])
        x, y, z, w = np.array([key["value"] for key in track["keys"]]).T
        t = frames / clip["fps"]
        assert clip["fps"] == animation.FRAMES_PER_SECOND
        np.testing.assert_allclose(t[-1], DURATION, atol=1.0 / clip["fps"])
        np.testing.assert_allclose(x, 0.0, atol=1e-12)
        np.testing.assert_allclose(y, 0.0, atol=1e-12)
        recorded_angle = 2.0 * np.arctan2(z, w)
        np.testing.assert_allclose(
            recorded_angle, np.interp(t, result.t, angle), atol=1e-5
        )
        assert np.ptp(recorded_angle) > 1e-3  # the arm moved


def test_record_html_writes_one_recording_per_page(paper, recorded, tmp_path):
    """The shared Meshcat is cleared between recordings."""
    path = animation.record_html(paper, "log", tmp_path / "log.html", DURATION / 2)
    page = path.read_text(encoding="utf-8")
    clip = _animation(page)[f"{ARM_PATH}/link_1"]
    (track,) = [t for t in clip["tracks"] if t["name"] == ".quaternion"]
    assert track["keys"][-1]["time"] <= round(DURATION / 2 * clip["fps"]) + 1


def test_unknown_design_is_refused(paper, tmp_path):
    with pytest.raises(ValueError, match="design 'nope': not in scenario 'paper'"):
        animation.record_html(paper, "nope", tmp_path / "x.html", DURATION)
    assert not (tmp_path / "x.html").exists()


def test_show_in_notebook_embeds_the_page(recorded):
    _, path = recorded
    shown = animation.show_in_notebook(path, height=300)
    match = re.fullmatch(
        r'<iframe srcdoc="([^"]*)" style="([^"]*)"></iframe>', shown._repr_html_()
    )
    assert match is not None
    assert html.unescape(match.group(1)) == Path(path).read_text(encoding="utf-8")
    assert "height: 300px" in match.group(2)


MODELS = Path(__file__).parent / "models"


def seven_dof_page(arm_lines: str) -> str:
    """The recorded page of a short tan run of a 7-dof arm given by ``arm_lines``
    (its directives and package map)."""
    zeros = "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
    ones = "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"
    text = f"""{arm_lines}
regressor: automatic
duration: 0.02
trajectory: {{kind: sine_ramp, amplitude: {ones}, frequency: 1.0}}
initial_state: {{q: {zeros}, v: {zeros}}}
controller:
  alpha: {ones}
  Kr: {ones}
  Delta: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
  Gamma: [1.0]
  designs: {{tan: {{k: {ones}}}}}
"""
    return animation.record_run(prepare(parse_scenario(text)), "tan").html


def test_a_mesh_by_package_url_is_drawn():
    """An arm loaded by directives whose link_0 visual is an OBJ mesh named by
    ``package://``: the page carries the mesh file itself."""
    models = MODELS / "fake_drake_models"
    sdf = "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf"
    page = seven_dof_page(
        f"""directives:
- add_model: {{name: iiwa, file: {sdf}}}
- add_weld: {{parent: world, child: iiwa::iiwa_link_0}}
package_map: {{drake_models: {models}}}"""
    )
    obj = (models / "iiwa_description" / "meshes" / "link_0.obj").read_bytes()
    meshes = [c for c in _commands(page) if obj in c]
    assert len(meshes) == 1
    assert _unpack(meshes[0])[0]["path"].startswith(
        "/drake/visualizer/iiwa/iiwa_link_0"
    )


def test_a_gltf_mesh_by_package_url_is_drawn():
    """A gripper welded on by directives, its finger a glTF mesh."""
    page = seven_dof_page(
        f"""directives:
- add_model: {{name: iiwa, file: package://blf_drake/iiwa14.urdf}}
- add_model: {{name: gripper, file: package://my_arm/urdf/gripper.urdf}}
- add_weld: {{parent: iiwa::link_ee, child: gripper::gripper}}
package_map: {{my_arm: {MODELS / "my_arm_package"}}}"""
    )
    gltf = b"blf_drake test fixture"  # the glTF file's generator string
    meshes = [_unpack(c)[0] for c in _commands(page) if gltf in c]
    assert len(meshes) == 1
    assert meshes[0]["path"].startswith("/drake/visualizer/gripper/gripper")
