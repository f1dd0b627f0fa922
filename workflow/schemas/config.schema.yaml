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
  render:
    type: object
    additionalProperties: false
    description: >-
      how the scenes' figures are rendered: the engine, and the fields of
      mpfluids.render.cycles.RenderParams (checked against the dataclass when the workflow loads;
      tests/render/test_cycles.py keeps these defaults and ranges equal to the dataclass's)
    properties:
      engine:
        enum: [pyvista, cycles]
        default: pyvista
        description: >-
          pyvista: rasterised off-screen panels; cycles: every panel ray-traced by Blender's Cycles
          on the CPU (needs Blender's Python module bpy, the 'blender' extra, in its own venv
          ~/.cache/mpfluids/bpy-venv or MPFLUIDS_BPY_PYTHON; usd-core on this side)
      panel_height:
        type: integer
        minimum: 16
        maximum: 4096
        default: 360
        description: "height of each panel [pixels], both engines; the width follows the container's shape"
      samples:
        type: integer
        minimum: 1
        maximum: 4096
        default: 16
        description: "Cycles: path-tracing samples per pixel (at most; adaptive sampling may stop earlier)"
      denoise:
        type: boolean
        default: true
        description: "Cycles: denoise each panel with OpenImageDenoise (if Blender's build has it)"
      transmission:
        type: number
        minimum: 0
        maximum: 1
        default: 0.25
        description: "Cycles: the liquids' transmission weight, 0 opaque glossy to 1 clear coloured liquid"
