"""The data-entry app (issue 17): the paper's simulator GUI, on Panel.

Widgets for the robot, subject, gait, controller and integrator, the simulation time, a Run
button with a progress bar, then the meshcat animation, the plots and the summary table. The
same :class:`BipedApp` works inline in a notebook and as the page ``biped-pin app`` serves on
127.0.0.1. Importing this package loads no GUI library; each name loads on first use.

=================  ==============================================================
name               what it does
=================  ==============================================================
BipedApp           the app object (display it in a notebook, or serve it)
serve_app          serve it on 127.0.0.1 until Ctrl-C
run_app            one run and what the app shows of it (:class:`AppRun`)
simulate_form      ``run_config`` for a chosen simulation time
form_config        the run config and simulation time of the form's values
FIELDS             the form's rows (``[table] key``, label with unit, widget kind)
choice_lists       the lists the drop-downs offer
=================  ==============================================================
"""

from __future__ import annotations

from biped_pin._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "BipedApp": "biped_pin.app.ui",
    "serve_app": "biped_pin.app.server",
    "AppRun": "biped_pin.app.runner",
    "run_app": "biped_pin.app.runner",
    "simulate_form": "biped_pin.app.runner",
    "FIELDS": "biped_pin.app.form",
    "Field": "biped_pin.app.form",
    "form_config": "biped_pin.app.form",
    "default_values": "biped_pin.app.form",
    "choice_lists": "biped_pin.app.choices",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
