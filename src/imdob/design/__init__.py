"""``imdob design``: choose every observer's parameters for the user's arm at the user's rate.

:mod:`~imdob.design.samples` builds the uncertainty the design must cover and the torque the
model leaves out along the reference; :mod:`~imdob.design.families` says how each observer is
parameterised by one bandwidth; :mod:`~imdob.design.evaluate` judges one candidate in
milliseconds (sampled-loop spectral radius and continuous coupled poles at every sample, the
linear prediction of the steady-state error); :mod:`~imdob.design.search` searches, confirms
the finalists by sampled-data runs and returns a :class:`~imdob.design.result.DesignResult`.
"""
