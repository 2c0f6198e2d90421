"""Optional pictures rendered by OVITO (``cellshrink render --ovito``), from the states' ``final.vtp``.

OVITO's Python module renders only where the Vulkan loader (libvulkan.so.1) and a driver are
installed, and not under Qt's ``offscreen`` platform (measured with OVITO 3.17; docs/viewing.md).
So the rendering runs in a child process, with ``QT_QPA_PLATFORM`` unset: whatever OVITO prints or
however it fails, the caller gets one :class:`OvitoUnavailable` line. The default pictures of
``cellshrink render`` (matplotlib) need no OVITO.

Run as ``python -m cellshrink.render.ovito IN.vtp OUT.png [IN OUT ...]`` (the child).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

SIZE = (900, 700)  # pixels
TIMEOUT_S = 600
_ERROR = "CELLSHRINK-OVITO-ERROR: "


class OvitoUnavailable(RuntimeError):
    """OVITO is missing or cannot render on this machine; ``str()`` is one line."""


def _hint(message: str) -> str:
    if "vulkan" in message.lower():
        return ("OVITO needs the Vulkan loader and a driver (Debian/Ubuntu: libvulkan1 mesa-vulkan-drivers) "
                "and QT_QPA_PLATFORM unset; the pictures without --ovito need neither")
    return "the pictures without --ovito need no OVITO"


def render_ovito(pairs: list[tuple[Path, Path]]) -> list[Path]:
    """Render each ``(final.vtp, picture.png)`` pair with OVITO; return the pictures written.

    Raises OvitoUnavailable (one line) when OVITO is not installed or cannot render here; then
    no picture is written."""
    if importlib.util.find_spec("ovito") is None:
        raise OvitoUnavailable("--ovito: the OVITO Python module is not installed (pip install ovito); "
                               + _hint(""))
    temps = [out.with_name(f".{out.stem}.ovito-tmp{out.suffix}") for _, out in pairs]
    args = [str(a) for (vtp, _), tmp in zip(pairs, temps) for a in (vtp, tmp)]
    env = {k: v for k, v in os.environ.items() if k != "QT_QPA_PLATFORM"}
    try:
        done = subprocess.run([sys.executable, "-m", "cellshrink.render.ovito", *args], capture_output=True,
                              text=True, env=env, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        done = None
    if done is None or done.returncode != 0:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        if done is None:
            message = f"no picture after {TIMEOUT_S} s"
        else:
            lines = [ln[len(_ERROR):] for ln in done.stdout.splitlines() if ln.startswith(_ERROR)]
            tail = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
            message = lines[0] if lines else tail
        raise OvitoUnavailable(f"--ovito: OVITO cannot render on this machine: {message}; {_hint(message)}")
    for (_, out), tmp in zip(pairs, temps):
        os.replace(tmp, out)
    return [out for _, out in pairs]


def _render_one(vtp: str, png: str) -> None:  # pragma: no cover - needs a Vulkan-capable machine
    """The child's work for one state: particles coloured by type, cut at the centroid's z."""
    import numpy as np
    from ovito.io import import_file
    from ovito.modifiers import ComputePropertyModifier, SliceModifier
    from ovito.vis import TachyonRenderer, Viewport

    pipeline = import_file(vtp)
    positions = np.asarray(pipeline.compute().particles.positions)
    extent = float(np.max(np.ptp(positions, axis=0)))
    radius = 0.5 * (extent**3 / max(len(positions), 1)) ** (1.0 / 3.0) * 0.8
    pipeline.modifiers.append(ComputePropertyModifier(output_property="Radius", expressions=[repr(radius)]))
    pipeline.modifiers.append(SliceModifier(normal=(0, 0, 1), distance=float(positions[:, 2].mean())))
    pipeline.add_to_scene()
    try:
        viewport = Viewport(type=Viewport.Type.Perspective, camera_dir=(-1.0, -0.6, -0.9))
        viewport.zoom_all()
        viewport.render_image(filename=png, size=SIZE, renderer=TachyonRenderer())
    finally:
        pipeline.remove_from_scene()


def _child_main(argv: list[str]) -> int:
    try:
        for vtp, png in zip(argv[0::2], argv[1::2]):
            _render_one(vtp, png)
    except Exception as err:  # report one line to the parent
        text = str(err).strip().splitlines()
        print(_ERROR + (text[0] if text else type(err).__name__), flush=True)
        return 3
    return 0


if __name__ == "__main__":  # pragma: no cover - the child process
    sys.exit(_child_main(sys.argv[1:]))
