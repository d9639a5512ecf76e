"""``make ccd SCHEDULER=slurm``: the study's pending runs as one SLURM job array, then a collect job (no YADE).

One job a module, imports pointing down this list:

- :mod:`.submit`: what to submit and the submission itself (``run_slurm``, ``submit``, ``wait_collect``);
- :mod:`.status`: where each run stands, from its folder and its array task (``slurm_status``);
- :mod:`.scripts`: the job table's sbatch scripts, filled from ``templates/`` (string.Template);
- :mod:`.ledger`: ``runs/<preset>/slurm/submissions.jsonl``, the record of every submission;
- :mod:`.commands`: the SLURM clients (sbatch, squeue, scontrol, sacct) and pure parsers of what they print;
- :mod:`.resources`: ``--mem`` and ``--time`` of a task from the preset and what was measured here.

The local scheduler's status (the run folders alone) is :mod:`analysis.runs.status`.
"""
