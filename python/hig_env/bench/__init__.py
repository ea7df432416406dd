"""The policy benchmark: ``python -m hig_env bench``.

Every policy runs on the same env (one ``gymnasium.make`` of the test split) and the same
episodes: episode ``i`` is ``env.reset(seed=seed + i, options={"trajectory": i % N})`` with N
test trajectories, so each policy sees the same trajectory and, because every random draw of
an episode is a function of the episode seed and the time step, the same measurement noise
and detection outcomes wherever it senses at the same time and place. Policies act through
the env's own action interface (:mod:`hig_env.policies`); a trained stable-baselines3 model
(PPO, A2C, DQN or MaskablePPO) plays through :class:`SB3Policy`, a trained RLlib policy (a
checkpoint) through :class:`hig_env.rllib.RLlibPolicy`. Because the episodes are independent,
they run in parallel on every core by default (``--workers``), or with ``--ray`` as Ray tasks
(:mod:`.ray_bench`), with the same records.

The metrics are the ones the env reports in the final step's ``info``: ``success`` (a
detection after t = 0), ``n_measurements`` (t = 0 included), ``ade`` (mean over t of
``DE(t) = |y_t - mu_{c*,t}|``, ``c*`` the highest-weight final component) and ``weight_kld``
(eq. 15); the wall time is the whole episode (reset, policy and env steps). ``DE(t)`` itself
is the core's (``TrackingCore.displacement_errors``), read at the episode's end for the plots.

One module per job:

* :mod:`.policies`: the reference policies by name (:data:`POLICY_NAMES`,
  :func:`make_policy`), the one place a benchmark policy is registered;
* :mod:`.learned`: loading a trained stable-baselines3 model (the ``train`` extra) and
  :class:`SB3Policy`; the factories of learned policies (SB3 and RLlib);
* :mod:`.episodes`: the env, the episode plan, :func:`play_episode` (one policy's record of
  one planned episode), :func:`run_policy` and the records;
* :mod:`.runner`: :func:`run_bench` over every policy and its result;
* :mod:`.payload`: the env shipped to a worker process or task;
* :mod:`.pool`: the episodes on several cores (``--workers``, default every core), with the
  records of the one-core run;
* :mod:`.ray_bench`: the episodes as Ray tasks (``--ray``), with the same records;
* :mod:`.output`: the output folder checked before any work, ``run.json`` and the journal
  (``episodes.csv``, ``episodes.jsonl``) appended per finished episode;
* :mod:`.recording`: a run's identity, ``--resume`` and the summary of what finished;
* :mod:`.stopping`: SIGINT and SIGTERM stop a run between episodes;
* :mod:`.report`: the summary rows (the core's summary), tables, record files and Markdown
  sections;
* :mod:`.plots`: the PNGs;
* :mod:`.multi`: ``bench --multi N_ROBOTS N_TARGETS``, the team planners (the keeping and the
  sequential allocations, and independent planning) and random robots (one sensing at a
  planner's rate) on the multi-robot env, with their own records, intervals and paired tests;
* :mod:`.cli`: the command's arguments and :func:`main`.

These are the building blocks of ``baselines/evaluate.py`` and ``baselines/reproduce_paper.py``
too, and all of them are importable from ``hig_env.bench``.
"""

from __future__ import annotations

from .cli import add_arguments, default_out_dir, env_kwargs_from, main
from .episodes import (
    DEFAULT_ENV,
    EPISODE_METRICS,
    EpisodeRecord,
    episode_plan,
    make_env,
    play_episode,
    run_policy,
)
from .learned import (
    SPACE_KWARGS,
    RLlibPolicyFactory,
    SB3Policy,
    SB3PolicyFactory,
    load_model,
    model_env_kwargs,
    require_train_extra,
)
from .plots import (
    plot_displacement_error,
    plot_heatcube,
    plot_measurements,
    plot_sensing_heatmap,
    write_plots,
)
from .policies import DEFAULT_POLICIES, POLICY_NAMES, make_policy
from .report import (
    RESULTS_PREAMBLE,
    format_table,
    markdown_table,
    summarize,
    update_markdown_section,
    write_records,
)
from .runner import BenchInterrupted, BenchResult, run_bench

__all__ = [
    "DEFAULT_ENV",
    "DEFAULT_POLICIES",
    "EPISODE_METRICS",
    "POLICY_NAMES",
    "RESULTS_PREAMBLE",
    "SPACE_KWARGS",
    "BenchInterrupted",
    "BenchResult",
    "EpisodeRecord",
    "RLlibPolicyFactory",
    "SB3Policy",
    "SB3PolicyFactory",
    "add_arguments",
    "default_out_dir",
    "env_kwargs_from",
    "episode_plan",
    "format_table",
    "load_model",
    "main",
    "make_env",
    "make_policy",
    "markdown_table",
    "model_env_kwargs",
    "play_episode",
    "plot_displacement_error",
    "plot_heatcube",
    "plot_measurements",
    "plot_sensing_heatmap",
    "require_train_extra",
    "run_bench",
    "run_policy",
    "summarize",
    "update_markdown_section",
    "write_plots",
    "write_records",
]
