"""The segmentation step: the cart-motion HMM and a fix-by-fix look at what it decoded."""

from __future__ import annotations

import numpy as np
from traitlets import Any, Dict, Float, Int, Unicode, observe

from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["SegmentationModel"]


def _none_or_float(value):
    return None if value is None else float(value)


class SegmentationModel(PanelModel):
    """Fit :class:`processing.motion.CartMotionHMM` to the raw fixes and step through it.

    Traits
    ------
    step, pass_spacing : float
        Model step between fixes and pass spacing (m).
    detour_states : int
        Odd number of sub-states of a detour (the detour depth).
    sigma : float or None
        GPS noise per axis (m); None estimates it from the data.
    states : numpy.ndarray of str or None
        Decoded motion kind of every fix (after :meth:`run`).
    posterior : pandas.DataFrame or None
        Probability of each motion kind per fix.
    index : int
        The current fix of the fix-by-fix view.
    current_state : str
        Motion kind of the current fix.
    current_posterior : dict of str to float
        Its posterior per kind.
    current_step, expected_step : tuple of float
        Observed step to the next fix and the expected step of the decoded
        state, (easting, northing) in m (NaN where undefined).
    fitted_sigma, fitted_step : float
        The noise and step the model used.

    Examples
    --------
    >>> from cartgps_widgets.models import LoaderModel
    >>> loader = LoaderModel(path="example_surveys/realistic_survey.csv", crs="EPSG:32616")
    >>> _ = loader.load()
    >>> seg = SegmentationModel(loader.shared)
    >>> seg.run().states_.size
    1417
    """

    depends_on = ("survey",)

    step = Float(0.05)
    pass_spacing = Float(0.5)
    detour_states = Int(5)
    sigma = Float(None, allow_none=True)
    states = Any(None, allow_none=True)
    posterior = Any(None, allow_none=True)
    segments = Any(None, allow_none=True)
    index = Int(0)
    n_fixes = Int(0)
    current_state = Unicode("")
    current_posterior = Dict()
    current_step = Any((np.nan, np.nan))
    expected_step = Any((np.nan, np.nan))
    fitted_sigma = Float(np.nan)
    fitted_step = Float(np.nan)

    def motion_parameters(self):
        """Parameters of :class:`~processing.motion.CartMotionHMM`, as a dict."""
        return {
            "step": float(self.step),
            "pass_spacing": float(self.pass_spacing),
            "detour_states": int(self.detour_states),
            "sigma": _none_or_float(self.sigma),
        }

    def run(self):
        """Fit the motion model to the raw fixes of ``shared.survey``.

        Returns
        -------
        processing.motion.CartMotionHMM
            The fitted model (also ``shared.motion``).
        """
        from processing.motion import CartMotionHMM

        with self.task("decoding the cart's motion"):
            survey = self.shared.require_survey()
            model = CartMotionHMM(**self.motion_parameters())
            self.report(0.1, "decoding the cart's motion")
            model.fit(survey.easting, survey.northing)
            self._model = model
            self.fitted_sigma = float(model.sigma_)
            self.fitted_step = float(model.step_)
            self.posterior = model.posterior_
            self.segments = model.segments_
            self.n_fixes = len(model.states_)
            self.states = np.asarray(model.states_)
            self.shared.motion = model
            counts = self.segments["kind"].value_counts()
            self.status = (
                f"{len(self.segments)} segments ("
                + ", ".join(f"{n} {k}" for k, n in counts.items())
                + f"); σ = {100 * model.sigma_:.2f} cm, step = {100 * model.step_:.1f} cm"
            )
            index = min(self.index, self.n_fixes - 1)
            self.index = index
            self._update_current(index)
        return model

    @observe("index")
    def _index_changed(self, change):
        if self.states is not None:
            clipped = int(np.clip(change["new"], 0, self.n_fixes - 1))
            if clipped != change["new"]:
                self.index = clipped
                return
            self._update_current(clipped)

    def _update_current(self, i):
        model = self._model
        self.current_state = str(self.states[i])
        if self.posterior is not None:
            row = self.posterior.iloc[i]
            self.current_posterior = {str(k): float(v) for k, v in row.items()}
        survey = self.shared.survey
        e, n = survey.easting, survey.northing
        if i + 1 < len(e):
            self.current_step = (float(e[i + 1] - e[i]), float(n[i + 1] - n[i]))
        else:
            self.current_step = (np.nan, np.nan)
        s = int(model.state_index_[i])
        if s >= 0:
            self.expected_step = tuple(float(v) for v in model.expected_steps_[s])
        else:
            self.expected_step = (np.nan, np.nan)

    def next(self):
        """Move to the next fix (stays at the last)."""
        self._require_run()
        self.index = min(self.index + 1, self.n_fixes - 1)

    def previous(self):
        """Move to the previous fix (stays at the first)."""
        self._require_run()
        self.index = max(self.index - 1, 0)

    def _require_run(self):
        if self.states is None:
            raise SurveyError("no decoded motion yet", fix="run the segmentation first")

    def describe_current(self):
        """One line on the current fix: its state, posterior and step vs the expected step."""
        if self.states is None:
            return "not run yet"
        step = np.hypot(*self.current_step)
        expected = np.hypot(*self.expected_step)
        p = self.current_posterior.get(self.current_state, np.nan)
        return (
            f"fix {self.index} of {self.n_fixes}: {self.current_state} "
            f"(posterior {p:.2f}); step {100 * step:.1f} cm vs expected {100 * expected:.1f} cm"
        )
