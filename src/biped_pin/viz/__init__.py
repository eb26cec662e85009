"""Visualisation of biped runs: meshcat animation, standalone HTML, Fig. 8, run report.

Everything here is imported lazily: ``import biped_pin.viz`` loads neither meshcat nor
matplotlib (nor needs a display); each name is imported on first use.

=========================  ==============================================================
name                       what it does
=========================  ==============================================================
MeshcatServer              a meshcat server subprocess bound to 127.0.0.1, never orphaned
Player                     live meshcat viewer of a model: display, play, record
AnimationOptions           frame rate, ghost, traces, camera of a recorded animation
build_scene_html           standalone HTML (no server, no network) of a recorded run
build_pose_html            the same for one pose of a model
notebook_iframe            a standalone page in a notebook cell (never blocks)
export_animation_html      the same, written atomically to a file
plot_sequence              Fig. 8: stroboscopic sagittal view over one gait cycle
plot_frame_strip           Fig. 8 as a strip of poses, one panel each
save_sequence              the sequence as PNG and SVG
write_report               one self-contained HTML report of a run
load_result_with_model     a saved result and the model it was made with (fingerprint check)
=========================  ==============================================================
"""

from __future__ import annotations

from biped_pin._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "AnimationInfo": "biped_pin.viz.animation",
    "AnimationOptions": "biped_pin.viz.animation",
    "build_pose_html": "biped_pin.viz.animation",
    "build_scene_html": "biped_pin.viz.animation",
    "notebook_iframe": "biped_pin.viz.animation",
    "export_animation_html": "biped_pin.viz.animation",
    "MeshcatServer": "biped_pin.viz.server",
    "server_processes": "biped_pin.viz.server",
    "Player": "biped_pin.viz.player",
    "cycle_window": "biped_pin.viz.sequence",
    "plot_frame_strip": "biped_pin.viz.sequence",
    "plot_sequence": "biped_pin.viz.sequence",
    "save_sequence": "biped_pin.viz.sequence",
    "write_report": "biped_pin.viz.report",
    "load_result_with_model": "biped_pin.viz.results",
    "model_for_result": "biped_pin.viz.results",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
