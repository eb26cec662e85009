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
write_report               one offline HTML report of a run (interactive plots, animation)
write_compare              several runs side by side in one offline HTML page
load_result_with_model     a saved result and the model it was made with (fingerprint check)
=========================  ==============================================================
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.viz.animation import AnimationInfo as AnimationInfo
    from biped_pin.viz.animation import AnimationOptions as AnimationOptions
    from biped_pin.viz.animation import build_pose_html as build_pose_html
    from biped_pin.viz.animation import build_scene_html as build_scene_html
    from biped_pin.viz.animation import export_animation_html as export_animation_html
    from biped_pin.viz.animation import notebook_iframe as notebook_iframe
    from biped_pin.viz.compare import write_compare as write_compare
    from biped_pin.viz.player import Player as Player
    from biped_pin.viz.report import write_report as write_report
    from biped_pin.viz.results import load_result_with_model as load_result_with_model
    from biped_pin.viz.results import model_for_result as model_for_result
    from biped_pin.viz.sequence import cycle_window as cycle_window
    from biped_pin.viz.sequence import plot_frame_strip as plot_frame_strip
    from biped_pin.viz.sequence import plot_sequence as plot_sequence
    from biped_pin.viz.sequence import save_sequence as save_sequence
    from biped_pin.viz.server import MeshcatServer as MeshcatServer
    from biped_pin.viz.server import server_processes as server_processes


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
