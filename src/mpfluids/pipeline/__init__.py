"""File-to-file stages shared by the command line and the Snakemake scripts."""
