"""A closed-loop run recorded in Meshcat, saved as one self-contained HTML file.

Drake's ``Meshcat.StaticHtml()`` inlines the viewer's javascript (meshcat.js,
stats.min.js, msgpack.min.js) and replaces the websocket connection with the
scene and the animation, each a msgpack command embedded as a base64
``data:`` URL: the file plays in a browser with no server and no network.
(The minified three.js inside names a CDN for WebXR controller models and a
WebXR help page; neither is loaded outside a VR session.)

One Meshcat server is started per process, on first use, and reused:
starting one takes a while and claims a port.
"""

from __future__ import annotations

import dataclasses
import functools
import html
import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, StartMeshcat

from blf_drake.atomic_files import write_file
from blf_drake.scenario import PreparedScenario, run_design
from blf_drake.systems.simulation import SimulationResult

#: Animation frames per simulated second (Drake's default).
FRAMES_PER_SECOND = 64.0
#: The initial view (the viewer can turn it): both shipped arms fill it.
CAMERA_IN_WORLD = (1.4, -1.6, 1.3)
TARGET_IN_WORLD = (0.2, 0.0, 0.3)


@functools.cache
def shared_meshcat() -> Meshcat:
    """The process's Meshcat server, started on the first call."""
    # Drake logs the server's URL at INFO on stderr; a recording does not
    # need the live server, and in a notebook that line is a stderr output.
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)
    try:
        return StartMeshcat()
    finally:
        drake_logger.setLevel(level)


@dataclasses.dataclass
class Recording:
    """One simulated run and its animation as a static HTML page."""

    result: SimulationResult
    html: str

    def save(self, path: Path | str) -> Path:
        """Writes the page to ``path`` (folders created), whole or not at all
        (:mod:`blf_drake.atomic_files`); returns the path."""
        return write_file(path, self.html)


def record_run(
    prepared: PreparedScenario, design: str, duration: float | None = None
) -> Recording:
    """Simulates ``design`` of the scenario while Meshcat records the arm.

    ``duration`` overrides the scenario's. The run is
    :func:`blf_drake.scenario.run_design`'s, logged the same way.
    """
    if design not in prepared.design_names:
        raise ValueError(
            f"design '{design}': not in scenario '{prepared.scenario.name}' "
            f"({', '.join(prepared.design_names)})"
        )
    meshcat = shared_meshcat()
    meshcat.Delete()  # the previous recording's arm, if any
    meshcat.DeleteRecording()
    meshcat.SetCameraPose(np.array(CAMERA_IN_WORLD), np.array(TARGET_IN_WORLD))
    # Nobody watches live: frames go to the recording only.
    meshcat.StartRecording(FRAMES_PER_SECOND, set_visualizations_while_recording=False)
    try:
        result = run_design(prepared, design, duration, meshcat=meshcat)
    finally:
        meshcat.StopRecording()
    meshcat.PublishRecording()
    return Recording(result, meshcat.StaticHtml())


def record_html(
    prepared: PreparedScenario,
    design: str,
    path: Path | str,
    duration: float | None = None,
) -> Path:
    """Records ``design`` of the scenario (see :func:`record_run`) to ``path``."""
    return record_run(prepared, design, duration).save(path)


@dataclasses.dataclass(frozen=True)
class InlinePage:
    """An HTML page that a notebook shows inline, in an iframe's ``srcdoc``
    (so no file server is needed)."""

    page: str = dataclasses.field(repr=False)
    height: int = 480

    def _repr_html_(self) -> str:
        return (
            f'<iframe srcdoc="{html.escape(self.page, quote=True)}" '
            f'style="width: 100%; height: {self.height}px; border: 0"></iframe>'
        )


def show_in_notebook(path: Path | str, height: int = 480) -> InlinePage:
    """The recorded page at ``path``, displayed inline as a cell's result."""
    return InlinePage(Path(path).read_text(encoding="utf-8"), int(height))
