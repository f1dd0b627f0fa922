"""Figures of the pipeline: PyVista off-screen panels, cut-aways and matplotlib plots."""
