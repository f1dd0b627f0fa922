"""Metrics of the pipeline: interface defects, surfaces, simulation health, density contrast, tables."""
