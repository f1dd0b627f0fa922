# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, the `cluster` extra):
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# Partition/account: set them here (slurm_partition, slurm_account) or in default-resources.
executor: slurm
jobs: 50
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  mem_mb: 4000
  runtime: 30
  cpus_per_task: 1
set-threads:
  simulate: 16
set-resources:
  simulate:
    mem_mb: 16000
    runtime: 2880
    cpus_per_task: 16
  extract:
    mem_mb: 32000
    runtime: 240
    cpus_per_task: 1
  measure_frame:
    mem_mb: 32000
    runtime: 120
    cpus_per_task: 1
  measure_health:
    mem_mb: 8000
    runtime: 60
    cpus_per_task: 1
  measure_density_contrast:
    mem_mb: 2000
    runtime: 10
    cpus_per_task: 1
  measure_tables:
    mem_mb: 4000
    runtime: 30
    cpus_per_task: 1
  render_scene:
    mem_mb: 16000
    runtime: 60
    cpus_per_task: 1
  render_sections:
    mem_mb: 4000
    runtime: 20
    cpus_per_task: 1
  render_plots:
    mem_mb: 4000
    runtime: 20
    cpus_per_task: 1
  report:
    mem_mb: 2000
    runtime: 10
    cpus_per_task: 1
