$schema: "https://json-schema.org/draft/2020-12/schema"
description: mpfluids pipeline configuration
type: object
additionalProperties: false
required: [results, scenes, methods]
properties:
  results:
    type: string
    description: output folder
  scenes:
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [file, scale, extract_times]
      properties:
        file: {type: string}
        scale: {type: number, exclusiveMinimum: 0, maximum: 1000}
        end: {type: number, exclusiveMinimum: 0}
        extract_times:
          type: array
          minItems: 1
          items: {type: number, minimum: 0}
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items:
      enum: [symmetric, anisotropic, multiphase]
  extract:
    type: object
    additionalProperties: false
    properties:
      symmetric: {type: object}
      anisotropic: {type: object}
      multiphase: {type: object}
