"""Campaigns: design sweeps and Monte Carlo robustness studies over many cases, run on Dask.

``imdob campaign FILE --out DIR`` reads a campaign file, runs every case on a Dask cluster and
writes one row per case, then a summary report. One module per step:

* :mod:`~imdob.campaign.keys` -- scenario keys (``observer.internal_model.sigma``), derived keys
  (payload, frequency scale), the scenario as a TOML mapping and back;
* :mod:`~imdob.campaign.spec` -- the campaign file: grid and random axes, seed, outputs;
* :mod:`~imdob.campaign.cases` -- case ``i`` and its reproducible random draws;
* :mod:`~imdob.campaign.outputs` -- what a case computes, the one adapter to the analyses;
* :mod:`~imdob.campaign.runner` -- one case, one row, whatever happens to it;
* :mod:`~imdob.campaign.store` -- the results folder, ``results.csv``, resuming;
* :mod:`~imdob.campaign.execute` -- the cluster, batches, rows as they finish (needs the
  ``campaign`` extra: ``pip install 'imdob[campaign]'``);
* :mod:`~imdob.campaign.summary`, :mod:`~imdob.campaign.figures`,
  :mod:`~imdob.campaign.report` -- maps, distributions, worst cases; ``report.md`` and
  ``report.html``.
"""
