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

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.app.choices import choice_lists as choice_lists
    from biped_pin.app.form import FIELDS as FIELDS
    from biped_pin.app.form import Field as Field
    from biped_pin.app.form import default_values as default_values
    from biped_pin.app.form import form_config as form_config
    from biped_pin.app.runner import AppRun as AppRun
    from biped_pin.app.runner import run_app as run_app
    from biped_pin.app.runner import simulate_form as simulate_form
    from biped_pin.app.server import serve_app as serve_app
    from biped_pin.app.ui import BipedApp as BipedApp


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
