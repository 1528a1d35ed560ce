"""Monte Carlo campaigns: scenarios x controllers x seeds x parameter variations.

spec.py       the campaign file model (TOML, validated; errors name file and key)
overrides.py  dotted-key overrides of a validated model, re-validated after each change
plan.py       a campaign expanded into runs (ids, seeds, drawn parameters) and tasks
runs.py       a task as a pure function: runs -> one metrics row per run
stats.py      bootstrap intervals, Wilcoxon signed-rank, paired comparisons, claim fractions
claims.py     the paper's claims checked on one seed's runs
figures.py    ECDFs per metric and controller, claim fractions, scatter over a parameter
summary.py    summary.md / summary.json from the rows
execute.py    the runs on Dask (a LocalCluster or an existing scheduler) or serially; resume
progress.py   progress.json: state and runs done/failed, for a watcher outside the process

Nothing here knows of the web; the CLI (cli/campaign.py) is the only caller (the console runs
that CLI in a process of its own).
"""
