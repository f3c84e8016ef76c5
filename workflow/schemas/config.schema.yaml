$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  A granular study (issue 3): the Sobol' design, the uncertain parameters, the scenes and the
  analysis settings. Validated by Snakemake's `validate` when the workflow is parsed; the semantic
  checks that a schema cannot express (N a power of two, lower < upper, the validity box of each
  scene) follow in granular.study.resolve_config. Defaults live in granular.study.DEFAULTS.
type: object
additionalProperties: false
properties:
  study:
    type: string
    pattern: "^[^/]+$"
    description: name of the study; results go to results/{study}/{scene}/
  seed:
    type: integer
    minimum: 0
    description: seed of the scrambled Sobol' sequence, the bootstrap and the audit subsample
  N:
    type: integer
    minimum: 4
    description: base sample size, a power of two; N (D+2) model runs, N (2D+2) with second_order
  second_order:
    type: boolean
  fidelity:
    enum: [closed_form, reduced, full, adaptive]
  wave_speed:
    oneOf:
      - enum: [isothermal, isentropic]
      - type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [isothermal, isentropic]
  shards:
    type: integer
    minimum: 1
    description: number of independent evaluation jobs per scene
  invalid_samples:
    enum: [refuse, drop]
    description: refuse a box that crosses the validity limit, or drop the Sobol' blocks of invalid samples
  dummy_parameter:
    type: boolean
  progress_seconds:
    type: number
    exclusiveMinimum: 0
  rtol:
    type: number
    minimum: 1.0e-14
    maximum: 1.0e-2
    description: relative tolerance of the full model's integrator (fidelity full and adaptive)
  sobol:
    type: object
    additionalProperties: false
    properties:
      confidence_level:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
      bootstrap:
        type: integer
        minimum: 2
      transform:
        enum: [none, log10]
  separation:
    type: object
    additionalProperties: false
    properties:
      threshold:
        type: number
        exclusiveMinimum: 0
      quantiles:
        type: array
        minItems: 1
        items:
          type: number
          minimum: 0
          maximum: 1
      n_worst:
        type: integer
        minimum: 1
      bins:
        type: integer
        minimum: 1
      fail:
        type: boolean
  adaptive:
    type: object
    additionalProperties: false
    properties:
      threshold:
        type: number
        exclusiveMinimum: 0
      audit_fraction:
        type: number
        minimum: 0
        maximum: 1
  scenes:
    type: object
    minProperties: 1
    propertyNames:
      pattern: "^[^/]+$"
    additionalProperties:
      oneOf:
        - type: "null"
        - type: object
          additionalProperties: false
          required: [kind, phi1]
          properties:
            kind:
              enum: [step, from_rest, arrest]
            phi0:
              type: number
              exclusiveMinimum: 0
              exclusiveMaximum: 90
            phi1:
              type: number
              exclusiveMinimum: 0
              exclusiveMaximum: 90
  parameters:
    type: object
    propertyNames:
      enum: [e, alpha, nu, mu_w, W, Z, S, psi, c_hat, xi]
    additionalProperties:
      oneOf:
        - type: "null"
        - type: object
          additionalProperties: false
          required: [distribution, lower, upper]
          properties:
            distribution:
              enum: [uniform, loguniform]
            lower: {type: number}
            upper: {type: number}
        - type: object
          additionalProperties: false
          required: [distribution, lower, upper, mean, sd]
          properties:
            distribution:
              const: truncnormal
            lower: {type: number}
            upper: {type: number}
            mean: {type: number}
            sd: {type: number, exclusiveMinimum: 0}
        - type: object
          additionalProperties: false
          required: [distribution, value]
          properties:
            distribution:
              const: constant
            value: {type: number}
required: [study, seed, N, scenes, parameters]
