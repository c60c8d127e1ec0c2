"""Batches and Monte Carlo campaigns.

- :func:`simulate_batch`: N runs of one closed loop at once, one generator per run
  derived from a root seed (run k reproducible alone with :func:`simulate_run`),
  vectorized over the batch dimension.
- :class:`Campaign`: a study over a parameter distribution on Dask (a LocalCluster or an
  existing scheduler), chunked into vectorized tasks, results in a SQLite
  :class:`ResultStore` written as each chunk finishes, resumable, with summary
  statistics and confidence intervals; a run may fly a scenario of its own
  (:class:`ScenarioSeeds`: e.g. a generated course per run).
"""

from rotorlab.campaign.batch import (
    BatchResult,
    RunSpec,
    run_generator,
    run_seed,
    simulate_batch,
    simulate_run,
)
from rotorlab.campaign.campaign import (
    Campaign,
    CampaignReport,
    CampaignSummary,
    MeanInterval,
    ProportionInterval,
    Scenario,
    mean_interval,
    run_chunk,
    wilson_interval,
)
from rotorlab.campaign.distributions import ParameterSpread, ScenarioSeeds
from rotorlab.campaign.store import ResultStore, RunRecord

__all__ = [
    "BatchResult",
    "Campaign",
    "CampaignReport",
    "CampaignSummary",
    "MeanInterval",
    "ParameterSpread",
    "ProportionInterval",
    "ResultStore",
    "RunRecord",
    "RunSpec",
    "Scenario",
    "ScenarioSeeds",
    "mean_interval",
    "run_chunk",
    "run_generator",
    "run_seed",
    "simulate_batch",
    "simulate_run",
    "wilson_interval",
]
