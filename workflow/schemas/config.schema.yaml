$schema: "https://json-schema.org/draft/2020-12/schema"
description: mpfluids pipeline configuration
type: object
additionalProperties: false
required: [results, scenes, methods]
properties:
  results:
    type: string
    description: output folder
  profile:
    type: string
    description: name of the profile (shown in the report)
  scenes:
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [file, scale, extract_times]
      properties:
        file: {type: string, description: scene YAML file relative to the repository root}
        scale: {type: number, exclusiveMinimum: 0, maximum: 1000, description: particle-count factor}
        end: {type: number, exclusiveMinimum: 0, description: "end time [s] (default: the scene's)"}
        extract_times:
          type: array
          minItems: 1
          items: {type: number, minimum: 0}
          description: "times [s] of the frames to extract; frame = round(t / frame_interval)"
        figure:
          type: object
          additionalProperties: false
          properties:
            number: {type: integer}
            rows: {enum: [methods, frames]}
            methods:
              type: array
              items: {enum: [symmetric, anisotropic, multiphase, partition]}
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items:
      enum: [symmetric, anisotropic, multiphase, partition]
  extract:
    type: object
    additionalProperties: false
    description: >-
      per method, fields of mpfluids.surface.ExtractParams (keys, types and ranges are checked
      against the dataclass when the workflow loads, naming the key and the allowed ones)
    properties:
      symmetric: {type: object}
      anisotropic: {type: object}
      multiphase: {type: object}
      partition: {type: object}
  measure:
    type: object
    description: >-
      fields of mpfluids.metrics.params.MeasureParams (checked against the dataclass when the
      workflow loads), e.g. free_surface_margin [h], subsamples, contact_level, min_interface_area [d^2]
