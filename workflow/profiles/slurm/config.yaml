# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, the `cluster` extra):
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# Partition/account: set them here (slurm_partition, slurm_account) or in default-resources.
# Each rule states its threads, memory and run time for a workstation; this profile only
# raises what the paper's particle counts need on a cluster node (the plugin asks SLURM for
# as many CPUs per task as the job's threads).
executor: slurm
jobs: 50
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
set-threads:
  simulate: 16
set-resources:
  simulate:
    mem_mb: 16000
    runtime: 2880
  extract:
    mem_mb: 32000
    runtime: 240
  measure_frame:
    mem_mb: 32000
    runtime: 120
  measure_health:
    mem_mb: 8000
    runtime: 60
  measure_tables:
    mem_mb: 4000
    runtime: 30
  render_scene:
    mem_mb: 16000
  render_sections:
    mem_mb: 4000
    runtime: 20
  render_closeups:
    mem_mb: 8000
    runtime: 20
  render_plots:
    mem_mb: 4000
    runtime: 20
