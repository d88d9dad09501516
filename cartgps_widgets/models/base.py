"""Shared state and the base of every panel model (no ipywidgets here).

A :class:`WorkbenchState` holds what the steps hand each other: the survey, its
correction, the grids, the anomalies and the dipole fits. Every panel model
(:class:`PanelModel`) reads and writes it, says which of its entries it depends
on, and becomes ``stale`` when one of them changes after it last ran.
"""

from __future__ import annotations

import contextlib

from traitlets import Any, Bool, Dict, Float, HasTraits, Instance, Unicode

from processing.errors import SurveyError

__all__ = ["PanelModel", "WorkbenchState", "SHARED"]

#: The entries of :class:`WorkbenchState`, in processing order.
SHARED = (
    "survey",
    "correction",
    "motion",
    "grids",
    "anomalies",
    "fits",
    "qc",
    "coverage",
    "targets",
)


class WorkbenchState(HasTraits):
    """What the panels share, one survey at a time.

    Attributes
    ----------
    survey : processing.Survey or None
        The survey as read by the loader.
    correction : processing.Correction or None
        The corrected positions the later steps use.
    motion : processing.motion.CartMotionHMM or None
        The fitted motion model of the segmentation step.
    grids : dict of str to processing.anomalies.Grid
        Gridded channels (background level removed), by channel name.
    anomalies : pandas.DataFrame or None
        Picked anomalies of the dipole step.
    fits : pandas.DataFrame or None
        Dipole fits, one row per dipole (:func:`processing.anomalies.fits_table`).
    qc, coverage : processing.anomalies.SurveyQC, processing.anomalies.Coverage, or None
        The field QC and the coverage of the QC step; cleared when the correction or the
        grids change.
    targets : pandas.DataFrame or None
        The dig list (:func:`processing.anomalies.dig_list`) of the dipole step's fits of
        every anomaly; cleared when the fits change.
    """

    survey = Any(None, allow_none=True)
    correction = Any(None, allow_none=True)
    motion = Any(None, allow_none=True)
    grids = Dict()
    anomalies = Any(None, allow_none=True)
    fits = Any(None, allow_none=True)
    qc = Any(None, allow_none=True)
    coverage = Any(None, allow_none=True)
    targets = Any(None, allow_none=True)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        #: Called with no argument to make ``correction`` when a step needs one.
        self.correction_hook = None
        #: Called with a channel name to make ``grids[channel]`` when a step needs one.
        self.grid_hook = None
        #: Called with no argument to make ``qc`` and ``coverage`` when a step needs them.
        self.qc_hook = None
        self.observe(self._new_survey, names="survey")
        self.observe(self._new_positions, names=["correction", "grids"])
        self.observe(self._new_fits, names="fits")

    def _new_positions(self, change):
        # QC and coverage of other positions (or other channels' noise) are not this run's
        self.qc = None
        self.coverage = None

    def _new_fits(self, change):
        self.targets = None

    def _new_survey(self, change):
        # Results of another survey are no results for this one.
        self.correction = None
        self.motion = None
        self.grids = {}
        self.anomalies = None
        self.fits = None
        self.qc = None
        self.coverage = None
        self.targets = None

    def require_survey(self):
        """The survey, or a :class:`~processing.errors.SurveyError` saying to load one."""
        if self.survey is None:
            raise SurveyError("no survey loaded", fix="load a survey in the loader panel first")
        return self.survey

    def require_correction(self):
        """The correction, made by ``correction_hook`` when there is none yet."""
        self.require_survey()
        if self.correction is None and self.correction_hook is not None:
            self.correction_hook()
        if self.correction is None:
            raise SurveyError(
                "no corrected positions yet", fix="apply a method in the filters panel first"
            )
        return self.correction

    def require_qc(self):
        """The field QC and the coverage, made by ``qc_hook`` when there are none yet."""
        self.require_correction()
        if (self.qc is None or self.coverage is None) and self.qc_hook is not None:
            self.qc_hook()
        if self.qc is None or self.coverage is None:
            raise SurveyError("no field QC yet", fix="run the QC panel first")
        return self.qc, self.coverage

    def require_grid(self, channel):
        """The grid of ``channel``, made by ``grid_hook`` when there is none yet."""
        if channel not in self.grids and self.grid_hook is not None:
            self.grid_hook(channel)
        if channel not in self.grids:
            raise SurveyError(
                f"channel '{channel}' is not gridded yet", fix="grid it in the gridding panel"
            )
        return self.grids[channel]


class PanelModel(HasTraits):
    """Base of the panel models: parameters, status, error, progress and staleness.

    Subclasses list in ``parameters`` the traits that are parameters of
    ``processing/workflow/notebooks/survey_report.ipynb`` (same names), and in ``depends_on`` the
    :class:`WorkbenchState` entries whose change makes their result stale.

    Parameters
    ----------
    shared : WorkbenchState, optional
        The state shared with the other panels; a new one by default.
    **kwargs
        Initial trait values.
    """

    #: Traits that are report-notebook parameters, by the same name.
    parameters: tuple = ()
    #: Shared entries this panel's result is computed from.
    depends_on: tuple = ()

    shared = Instance(WorkbenchState)
    #: One line on what the panel did last (or is doing).
    status = Unicode("")
    #: The message of the last failure, empty when the last run succeeded.
    error = Unicode("")
    #: True while a run is in progress.
    busy = Bool(False)
    #: Fraction done of the current run, 0 to 1.
    progress = Float(0.0)
    #: True when an entry this panel depends on changed since it last ran.
    stale = Bool(False)

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared=shared if shared is not None else WorkbenchState(), **kwargs)
        if self.depends_on:
            self.shared.observe(self._upstream_changed, names=list(self.depends_on))
        self._running = False

    def _upstream_changed(self, change):
        if not self._running:
            self.stale = True

    def get_state(self):
        """The panel's report parameters.

        Returns
        -------
        dict
            Parameter name to value, exactly the names ``survey_report.ipynb``
            takes (a subset of them), so that
            ``processing.workflow.run_report(**state)`` reproduces the panel.
        """
        return {name: getattr(self, name) for name in self.parameters}

    def set_state(self, **params):
        """Set report parameters of this panel by name (unknown names raise).

        Parameters
        ----------
        **params
            Names from ``parameters``.
        """
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            raise SurveyError(
                f"{type(self).__name__} has no parameter {', '.join(unknown)}",
                fix=f"use one of {', '.join(self.parameters) or '(none)'}",
            )
        for name, value in params.items():
            setattr(self, name, value)

    def report(self, fraction, message=""):
        """Progress callback in the processing convention ``progress(fraction, message)``."""
        self.progress = float(min(max(fraction, 0.0), 1.0))
        if message:
            self.status = str(message)

    @contextlib.contextmanager
    def task(self, message):
        """Run a block as the panel's task: busy, progress, status, errors on ``error``.

        The exception is re-raised after its message is put on ``error``, so a
        caller in Python sees it and a view shows it.
        """
        self.error = ""
        self.busy = True
        self._running = True
        self.report(0.0, message)
        try:
            yield
        except Exception as err:
            self.error = (
                str(err) if isinstance(err, SurveyError) else f"{type(err).__name__}: {err}"
            )
            self.status = "failed"
            raise
        else:
            self.stale = False
            self.progress = 1.0
        finally:
            self._running = False
            self.busy = False
