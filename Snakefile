include: "workflow/Snakefile"


# Snakemake ignores a default target defined in an included file (snakemake/snakemake#2773),
# so the default lives here and only points at the workflow's `all`.
rule default:
    default_target: True
    input:
        rules.all.input,
