"""The app itself: a Panel layout of the form, a Run button, a progress bar, the animation,
the plots and the summary table.

One :class:`BipedApp` object is the app in a notebook (display it, or ``app.run()`` from a
cell) and, one per browser session, on the page ``biped-pin app`` serves. Run starts the run
in a background thread, so the page keeps answering; Panel forwards the widget updates of
that thread to the page.
"""

from __future__ import annotations

import html
import sys
import tempfile
import threading
import traceback
from pathlib import Path
from typing import Any

from biped_pin.app.form import (
    DURATION,
    Field,
    available_fields,
    default_values,
    field_choices,
    form_config,
)
from biped_pin.app.runner import AppRun, run_app
from biped_pin.config import RunConfig
from biped_pin.errors import BipedError, ConfigError, MissingDependencyError

__all__ = ["BipedApp", "require_panel"]

_TITLES = {
    "model": "Robot",
    "subject": "Subject",
    "actuator": "Actuator (every joint)",
    "gait": "Gait",
    "controller": "Controller",
    "simulation": "Integrator",
    "environment": "Environment (treadmill, support, resistance)",
    "run": "Run",
}
_ANIMATION_HEIGHT = 520  # [px]
_GAIT_SUFFIXES = (".csv", ".mot", ".sto")  # what biped_pin.gait.files reads


def require_panel() -> Any:
    """Import Panel, or raise :class:`MissingDependencyError` naming the ``app`` extra."""
    try:
        import panel
    except ModuleNotFoundError as exc:
        raise MissingDependencyError("panel", "app") from exc
    return panel


class BipedApp:
    """The data-entry app of a run (``config``: the starting values, default ``RunConfig()``;
    ``fps`` [1/s]: the animation's frame rate).

    ``widgets`` maps each :attr:`~biped_pin.app.form.Field.name` (``"controller.kp"``,
    ``"run.duration"``, ...) to its widget; ``layout`` is the whole app, ``results`` its
    results column (animation, summary, plots); ``last`` is the latest :class:`AppRun`;
    ``status_text`` the status line (``"done: 3.000 s simulated"``, ``"error: ..."``).
    ``upload``: the gait-file upload (next to the ``gait.file`` path box): an uploaded file
    is kept in a folder of this app's own (removed with the app) and its path typed into
    the box.
    """

    def __init__(self, config: RunConfig | None = None, *, fps: float = 30.0) -> None:
        from biped_pin.viz.animation import AnimationOptions

        pn = require_panel()
        self.base = config or RunConfig()
        self.fps = AnimationOptions(fps=fps).fps  # checked now, not at the first Run
        self.last: AppRun | None = None
        self._thread: threading.Thread | None = None
        defaults = default_values(self.base)
        self.fields = (*available_fields(self.base), DURATION)
        self.widgets = {f.name: _widget(pn, f, defaults[f.name]) for f in self.fields}
        button = pn.widgets.Button
        colour = "color" if "color" in button.param else "button_type"  # Panel >= 1.9: color
        self.run_button = button(
            **{_label_key(button): "Run", colour: "primary"}, css_classes=["biped-run"], width=120
        )
        self.run_button.on_click(lambda _event: self.start())
        self.progress = pn.indicators.Progress(
            value=0, max=100, width=200, css_classes=["biped-progress"]
        )
        self.status = pn.pane.HTML("", min_width=360)
        self.status_text = ""
        self._set_status("ready", "set the inputs and press Run")
        self.summary = pn.pane.HTML("", sizing_mode="stretch_width")
        self.animation = pn.pane.HTML("", sizing_mode="stretch_width")
        self.plots = pn.Column(sizing_mode="stretch_width")
        groups: dict[str, list[Any]] = {}
        for f in self.fields:
            groups.setdefault(f.table, []).append(self.widgets[f.name])
        self._uploads: tempfile.TemporaryDirectory[str] | None = None
        self.upload = pn.widgets.FileInput(
            accept=",".join(_GAIT_SUFFIXES), css_classes=["biped-gait-upload"],
            **{_label_key(pn.widgets.FileInput): "or upload a gait file"},
        )  # fmt: skip
        self.upload.param.watch(self._uploaded, "value")
        if "gait.file" in self.widgets:
            gait = groups["gait"]
            gait.insert(gait.index(self.widgets["gait.file"]) + 1, self.upload)
        form = pn.Column(
            *(pn.Card(*ws, title=_TITLES.get(t, t), collapsible=False) for t, ws in groups.items()),
            width=360,
        )
        header = pn.Row(
            pn.pane.Markdown("## biped_pin: a simple biped tracking human gait", width=480),
            self.run_button,
            self.progress,
            self.status,
            sizing_mode="stretch_width",
        )
        self.results = pn.Column(
            pn.pane.Markdown("### Animation (grey: desired pose)"),
            self.animation,
            pn.pane.Markdown("### Actuator-sizing summary"),
            self.summary,
            pn.pane.Markdown("### Plots"),
            self.plots,
            sizing_mode="stretch_width",
        )
        self.layout = pn.Column(
            header,
            pn.Row(form, self.results, sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )

    def values(self) -> dict[str, Any]:
        """The form's current values by field name."""
        return {name: w.value for name, w in self.widgets.items()}

    def set(self, **values: Any) -> BipedApp:
        """Set widgets by field name with ``.`` as ``__``: ``set(controller__kp=900.0)``."""
        for key, value in values.items():
            name = key.replace("__", ".", 1)
            if name not in self.widgets:
                raise ConfigError(f"the app has no input {name!r}; inputs: {sorted(self.widgets)}")
            kind = next(f.kind for f in self.fields if f.name == name)
            if kind == "number_or_choice" and isinstance(value, int | float):
                value = repr(float(value))  # the box is text: a number or a word
            self.widgets[name].value = value
        return self

    def run(self) -> AppRun | None:
        """Run the form's inputs in this thread and show the outcome (None on bad input or a
        failed run: the status line says why)."""
        self.run_button.disabled = True
        try:
            config, duration = form_config(self.values(), self.base)
            out = run_app(config, duration, fps=self.fps, on_stage=self._stage)
        except BipedError as exc:
            self._fail(" ".join(str(exc).split()))
            return None
        except Exception as exc:  # noqa: BLE001 - the page must survive any failed run
            traceback.print_exc(file=sys.stderr)
            self._fail(f"{type(exc).__name__}: {exc}")
            return None
        finally:
            self.run_button.disabled = False
        self._show(out)  # the results first: "done" on the page means they are there
        self.progress.value = 100
        n = len(out.warnings)
        more = f", {n} warning{'s' * (n > 1)} (see the summary)" if n else ""
        self._set_status("done", f"{out.result.duration:.3f} s simulated{more}")
        return out

    def start(self) -> threading.Thread | None:
        """Run in a background thread (what the Run button does); None if one is running."""
        if self._thread is not None and self._thread.is_alive():
            return None
        self._thread = threading.Thread(target=self.run, name="biped-pin-app-run", daemon=True)
        self._thread.start()
        return self._thread

    def servable(self, title: str = "biped_pin") -> Any:
        """The layout marked servable (``panel serve`` of a notebook or script)."""
        return self.layout.servable(title=title)

    def __repr__(self) -> str:
        return f"BipedApp({len(self.widgets)} inputs; {self.status_text})"

    def __panel__(self) -> Any:
        return self.layout

    def _repr_mimebundle_(self, include: Any = None, exclude: Any = None) -> Any:
        return self.layout._repr_mimebundle_(include, exclude)

    def _uploaded(self, event: Any) -> None:
        """Keep an uploaded gait file and type its path into the ``gait.file`` box."""
        name = Path(str(self.upload.filename or "")).name
        if not event.new or not name:
            return
        if Path(name).suffix.lower() not in _GAIT_SUFFIXES:
            self._fail(f"gait file {name!r}: give a {', '.join(_GAIT_SUFFIXES)} file")
            return
        if self._uploads is None:
            self._uploads = tempfile.TemporaryDirectory(prefix="biped-pin-app-")
        path = Path(self._uploads.name) / name
        path.write_bytes(bytes(event.new))
        self.widgets["gait.file"].value = str(path)
        self._set_status("ready", f"gait file {name} uploaded ({path.stat().st_size} bytes)")

    def _stage(self, fraction: float, text: str) -> None:
        self.progress.value = round(100 * fraction)
        self._set_status("running", text)

    def _set_status(self, state: str, text: str) -> None:
        self.status_text = f"{state}: {text}"
        self.status.object = _status(state, text)

    def _fail(self, message: str) -> None:
        self.progress.value = 0
        self._set_status("error", message)

    def _show(self, out: AppRun) -> None:
        pn = require_panel()
        self.last = out
        r, a = out.result, out.animation
        i = r.info
        facts = (
            f"{i.model_name}, {i.controller}, {i.integrator} dt = {i.dt:g} s, "
            f"{r.duration:.3f} s simulated in {i.wall_time:.2f} s ({i.status})"
        )
        notes = "".join(
            f'<p class="biped-warning" style="color:#8a5a00">{html.escape(n)}</p>'
            for n in out.warnings
        )
        if "gait_file" in i.extra:
            from biped_pin.gait.trial import describe_gait_file

            text = html.escape(describe_gait_file(i.extra["gait_file"])).replace("\n", "<br>")
            notes += f'<p class="biped-gait-file">{text}</p>'
        self.summary.object = (
            f'<p class="biped-facts">{html.escape(facts)}</p>{notes}'
            '<pre class="biped-summary" style="overflow-x:auto">'
            f"{html.escape(r.summary().to_text())}</pre>"
        )
        self.animation.object = (
            f"<p>{a.duration:.3f} s at {a.fps:g} frames/s ({a.n_frames} frames); "
            "Open Controls &rarr; Animations to pause and scrub.</p>"
            f'<iframe class="biped-animation" style="width:100%;height:{_ANIMATION_HEIGHT}px;'
            f'border:1px solid #ccc" srcdoc="{html.escape(out.scene_html, quote=True)}"></iframe>'
        )
        panes: list[Any] = []
        for fig in out.figures:
            panes += [
                pn.pane.Markdown(f"#### {fig.spec.title}\n{fig.spec.caption}"),
                pn.pane.PNG(fig.png, width=760, alt_text=fig.spec.stem, css_classes=["biped-plot"]),
            ]
        self.plots.objects = panes


def _widget(pn: Any, field: Field, value: Any) -> Any:
    kinds = {"choice": pn.widgets.Select, "float": pn.widgets.FloatInput,
             "int": pn.widgets.IntInput, "bool": pn.widgets.Checkbox}  # fmt: skip
    cls = kinds.get(field.kind, pn.widgets.TextInput)
    common = {_label_key(cls): field.label, "css_classes": [f"biped-{field.table}-{field.key}"]}
    if field.kind == "choice":
        return cls(options=list(field_choices(field)), value=value, **common)
    if field.kind == "float":
        return cls(value=value, step=field.step or 0.1, **common)
    if field.kind == "int":
        return cls(value=value, step=int(field.step or 1), start=1, **common)
    if field.kind == "bool":
        return cls(value=bool(value), **common)
    if field.kind == "number_or_choice":
        hint = "a number or " + " / ".join(field_choices(field))
        return cls(value=value, placeholder=hint, **common)
    return cls(value=value, **common)


def _label_key(widget: Any) -> str:
    """``label`` (Panel >= 1.9), else ``name`` (older Panel): the widget's caption."""
    return "label" if "label" in widget.param else "name"


def _status(state: str, text: str) -> str:
    colour = {"error": "#b00020", "done": "#1b5e20"}.get(state, "#333")
    return (
        f'<div class="biped-status" data-state="{state}" style="color:{colour}">'
        f"{html.escape(state)}: {html.escape(text)}</div>"
    )
