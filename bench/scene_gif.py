"""``python -m bench.scene_gif``: what drawing only the moving artists buys ``scene.gif``.

The disc-bounded double integrator (``configs/double_integrator_disc.yaml``, 500 steps, θ₀) is
run once into a temporary directory; then its 48-frame ``scene.gif`` is drawn in alternating
rounds the way rfggd draws it (the static scene rendered once, the robot, trail, cross and
caption drawn on it per frame: ``save_blitted_gif``) and with every frame redrawn whole
(``save_gif``, as the leader-follower's GIF is drawn), in this process. Prints the medians and
their ratio.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from typer.testing import CliRunner

from bench.timing import _interleaved_medians
from rfggd_cli.cli import app
from rfggd_cli.plots import scene_animation, style

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        args = ["run", str(ROOT / "configs" / "double_integrator_disc.yaml"), "--set",
                "adaptation.method=none", "--out", str(run), "-q"]  # fmt: skip
        assert CliRunner().invoke(app, args).exit_code == 0
        metrics = json.loads((run / "metrics.json").read_text())

        def blitted() -> None:
            scene_animation.redraw_scene_animation(run, metrics)

        def whole() -> None:
            drawn = scene_animation.save_blitted_gif
            scene_animation.save_blitted_gif = (  # type: ignore[assignment]
                lambda fig, update, frames, out, fps, animated: style.save_gif(
                    fig, update, frames, out, fps
                )
            )
            try:
                scene_animation.redraw_scene_animation(run, metrics)
            finally:
                scene_animation.save_blitted_gif = drawn  # type: ignore[assignment]

        fast, slow = _interleaved_medians(blitted, whole, rounds=3, calls=(1, 1))
        print(f"scene.gif (48 frames): every frame redrawn {slow:.2f} s, the moving artists "
              f"only {fast:.2f} s: {slow / fast:.1f}x")  # fmt: skip


if __name__ == "__main__":
    main()
