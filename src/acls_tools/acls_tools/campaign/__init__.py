"""Monte Carlo landing campaigns: many seeded landings through the ROS-free runner, stored, scored and reported.

    python -m acls_tools.campaign run SPEC --out DIR [--cases N] [--workers W] [--scheduler tcp://HOST:PORT]
    python -m acls_tools.campaign report DIR
    python -m acls_tools.campaign rerun DIR --case K [--controller NAME] [--graph]

One job per module: `spec` (the campaign file, validated field by field), `sampling`
(seeds -> drawn parameters -> scenario), `scoring` (one flight -> its row of metrics),
`cases` (one case flown by every controller; the worker entry point), `engine` (the
batches on a process pool or a Dask cluster), `store` (Parquet parts, campaign.json),
`statistics` (Wilson intervals, Durand-Teper probabilities, percentiles), `report`
(figures and the offline HTML page), `rerun` (one case alone, compared with its row).

This file imports nothing heavy on purpose: `python -m acls_tools.campaign` sets the
BLAS thread count before numpy is first imported.
"""
