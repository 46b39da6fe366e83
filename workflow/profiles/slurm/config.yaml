# Snakemake 7 profile for a Slurm cluster: every scan one Slurm job (its threads and its memory,
# from the scan's grid, are the rule's resources; workflow/Snakefile), the cohort's table a
# small job. Usage:
#   snakemake -s workflow/Snakefile --profile workflow/profiles/slurm --config scans=DIR out=OUT
# Set the partition and account of your site here or on the command line
# (--default-resources slurm_partition=... slurm_account=...).
slurm: true
jobs: 200
latency-wait: 60
rerun-incomplete: true
keep-going: true
printshellcmds: true
default-resources:
  - runtime=60
  - mem_mb=2048
set-resources:
  - cohort:mem_mb=1024
  - cohort:runtime=10
