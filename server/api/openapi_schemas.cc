// Over 500 lines because it is data: one JSON Schema per body of the API, in pieces of a few
// schemas each (string literals stay short enough for every compiler).
#include "server/api/openapi_schemas.h"

#include <string_view>

namespace wmrlab {
namespace {

using json = nlohmann::json;

// Each piece is a JSON object of schemas; the pieces are merged in order.
constexpr std::string_view kPieces[] = {
    // --- shared pieces: numbers that may be non-finite, errors, issues --------------------------
    R"json({
  "Number": {
    "description": "a number; a non-finite one is the string \"NaN\", \"Infinity\" or \"-Infinity\" (docs/research-api.md, Non-finite numbers)",
    "anyOf": [{"type": "number"}, {"type": "string", "enum": ["NaN", "Infinity", "-Infinity"]}]
  },
  "NullableNumber": {
    "description": "a Number, or null where the value does not apply (a compare cell of a run without the metric, a band point no run reached)",
    "anyOf": [{"$ref": "#/components/schemas/Number"}, {"type": "null"}]
  },
  "Issue": {
    "type": "object",
    "description": "one problem of a request body",
    "required": ["pointer", "rule", "got", "message"],
    "properties": {
      "pointer": {"type": "string", "description": "JSON Pointer into the body; \"\" for the whole body"},
      "rule": {"type": "string", "description": "what the value must be"},
      "got": {"type": ["string", "null"], "description": "the value given as compact JSON text, cut at about 80 characters; null when missing"},
      "message": {"type": "string"}
    }
  },
  "ErrorCode": {
    "type": "string",
    "description": "what went wrong, for programs to branch on",
    "enum": ["bad_request", "bad_target", "batch_not_active", "batch_not_found", "body_too_large", "busy",
             "controller_connected", "cross_origin", "golden_not_found", "headers_too_large", "internal", "invalid", "invalid_body",
             "invalid_field", "invalid_json", "invalid_label", "invalid_message", "invalid_parameter", "invalid_params", "invalid_query",
             "invalid_scenario", "invalid_type", "method_not_allowed", "misdirected_host", "missing_field",
             "missing_parameter", "missing_subprotocol", "no_baseline", "no_batches", "no_catalog", "no_external_controller", "no_manifest", "no_presets",
             "no_research", "no_runs", "no_store", "no_trials", "no_tunings", "not_found", "out_of_range",
             "over_budget", "preset_exists", "preset_not_found", "preset_unreadable", "run_active",
             "run_not_active", "run_not_found", "run_not_started", "storage_full", "too_deep",
             "too_many_connections", "too_many_queued", "too_many_runs", "too_many_viewers", "tuning_not_active",
             "tuning_not_found", "unauthorized", "unknown_channel", "unknown_field", "unknown_parameter",
             "unknown_type", "unsupported_media_type", "upgrade_required",
             "file_not_found", "invalid_study", "no_studies", "study_not_found", "study_not_running", "too_many_studies"]
  },
  "Error": {
    "type": "object",
    "description": "every error answer: the message names the field, the value and the rule",
    "required": ["error"],
    "properties": {
      "error": {
        "type": "object",
        "required": ["code", "message", "field", "hint"],
        "properties": {
          "code": {"$ref": "#/components/schemas/ErrorCode"},
          "message": {"type": "string"},
          "field": {"type": ["string", "null"], "description": "a JSON Pointer into the body (\"\" the whole body), a query or path parameter's bare name, a header's name, \"method\" or \"target\"; null when the request is not at fault"},
          "hint": {"type": ["string", "null"]},
          "position": {"type": "integer", "minimum": 0, "description": "invalid_query: the 0-based character of the filter at fault"},
          "issues": {"type": "array", "items": {"$ref": "#/components/schemas/Issue"}, "description": "every problem, for validation errors (codes invalid, invalid_scenario, invalid_params)"}
        }
      }
    },
    "examples": [{"error": {"code": "invalid_parameter", "message": "limit must be an integer from 1 to 500, got \"0\"", "field": "limit", "hint": null}}]
  }
})json",
    // --- runs --------------------------------------------------------------------------------
    R"json({
  "RunStatus": {
    "type": "string",
    "enum": ["queued", "running", "finished", "stopped", "diverged", "controller_failed", "interrupted", "storage_full", "timeout", "controller_timeout"]
  },
  "RunSummary": {
    "type": "object",
    "description": "a run as GET /api/runs lists it; times: *_ms Unix milliseconds, end_time simulated seconds",
    "required": ["id", "name", "preset", "controller", "status", "message", "created_at_ms", "started_at_ms", "ended_at_ms",
                 "code_version", "end_time", "sample_count", "samples_dropped", "steps", "wall_seconds", "tags", "note"],
    "properties": {
      "id": {"type": "integer", "minimum": 1},
      "tags": {"$ref": "#/components/schemas/RunTags"},
      "note": {"type": "string", "maxLength": 10000},
      "metric_values": {"type": "object", "description": "GET /api/runs?metrics=: each metric asked for -> its value (null when the run has none)"},
      "name": {"type": "string"},
      "preset": {"type": ["string", "null"]},
      "controller": {"type": "string", "description": "the controller type"},
      "status": {"$ref": "#/components/schemas/RunStatus"},
      "message": {"type": "string", "description": "why the run ended as it did; \"\" when there is nothing to say"},
      "created_at_ms": {"type": "integer", "description": "Unix time, ms"},
      "started_at_ms": {"type": ["integer", "null"], "description": "Unix time, ms"},
      "ended_at_ms": {"type": ["integer", "null"], "description": "Unix time, ms"},
      "code_version": {"type": "string"},
      "end_time": {"type": ["number", "null"], "description": "simulated time reached, s"},
      "sample_count": {"type": "integer", "minimum": 0},
      "samples_dropped": {"type": "integer", "minimum": 0},
      "steps": {"type": ["integer", "null"], "minimum": 0},
      "wall_seconds": {"type": ["number", "null"], "description": "wall-clock time the run took, s"}
    },
    "examples": [{"id": 12, "name": "kanayama-circle", "preset": "kanayama-circle", "controller": "kanayama", "status": "finished",
                  "message": "", "created_at_ms": 1765990000000, "started_at_ms": 1765990000010, "ended_at_ms": 1765990000300,
                  "code_version": "0.1.0+abc123", "end_time": 20, "sample_count": 2001, "samples_dropped": 0, "steps": 20000,
                  "wall_seconds": 0.29, "tags": ["thesis"], "note": ""}]
  },
  "RunTags": {
    "type": "array", "maxItems": 32, "uniqueItems": true,
    "items": {"type": "string", "pattern": "^[A-Za-z0-9_.:-]{1,64}$"},
    "examples": [["thesis", "batch:7"]]
  },
  "PatchRunRequest": {
    "type": "object",
    "description": "a run's labels, any of them; tags replace the run's tags",
    "additionalProperties": false,
    "minProperties": 1,
    "properties": {"name": {"type": "string", "minLength": 1, "maxLength": 200}, "tags": {"$ref": "#/components/schemas/RunTags"},
                   "note": {"type": "string", "maxLength": 10000}},
    "examples": [{"name": "k1 = 2, the thesis run", "tags": ["thesis", "ch3"], "note": "before the wheel fix"}]
  },
  "MetricTree": {
    "description": "the run's metrics: nested objects whose leaves are Numbers (null: the metric does not apply, e.g. settling_time when never settled)",
    "anyOf": [
      {"$ref": "#/components/schemas/NullableNumber"},
      {"type": "array", "items": {"$ref": "#/components/schemas/MetricTree"}},
      {"type": "object", "additionalProperties": {"$ref": "#/components/schemas/MetricTree"}}
    ]
  },
  "Event": {
    "type": "object",
    "required": ["id", "t", "kind", "data"],
    "properties": {
      "id": {"type": "integer"},
      "t": {"type": "number", "description": "simulated time, s"},
      "kind": {"type": "string", "description": "e.g. params_changed"},
      "data": {"description": "the event's payload; params_changed: {\"params\", \"parameters\"}"}
    }
  },
  "RunRecord": {
    "description": "a run with its canonical scenario, channels with units, metrics and manifest",
    "allOf": [{"$ref": "#/components/schemas/RunSummary"}],
    "type": "object",
    "required": ["scenario", "channels", "channel_units", "metrics", "event_count", "manifest"],
    "properties": {
      "scenario": {"$ref": "#/components/schemas/Scenario"},
      "channels": {"type": "array", "items": {"type": "string"}},
      "channel_units": {"type": "array", "items": {"type": "string"}, "description": "one per channel, \"\" when unknown; empty for runs older than the units"},
      "channel_meta": {"type": "object", "description": "per channel: unit, and for enumerated channels (solver_status) description, values (code -> meaning) and flagged (codes that signal a problem)",
                       "additionalProperties": {"type": "object", "required": ["unit"], "properties": {"unit": {"type": "string"}, "description": {"type": "string"}, "values": {"type": "object", "additionalProperties": {"type": "string"}}, "flagged": {"type": "array", "items": {"type": "string"}}}}},
      "metrics": {"$ref": "#/components/schemas/MetricTree"},
      "event_count": {"type": "integer", "minimum": 0},
      "manifest": {"anyOf": [{"$ref": "#/components/schemas/Manifest"}, {"type": "null"}]}
    }
  },
  "RunDetail": {
    "description": "one run whole: the record and its first 1000 events (all of them, paged: GET /api/runs/{id}/events)",
    "allOf": [{"$ref": "#/components/schemas/RunRecord"}],
    "type": "object",
    "required": ["events"],
    "properties": {"events": {"type": "array", "items": {"$ref": "#/components/schemas/Event"}}}
  },
  "RunList": {
    "type": "object",
    "required": ["runs", "total", "limit", "offset"],
    "properties": {
      "runs": {"type": "array", "items": {"$ref": "#/components/schemas/RunSummary"}},
      "total": {"type": "integer", "minimum": 0, "description": "runs matching the filter, all pages"},
      "limit": {"type": "integer"},
      "offset": {"type": "integer"}
    }
  },
  "EventList": {
    "type": "object",
    "required": ["run_id", "events", "limit", "offset"],
    "properties": {
      "run_id": {"type": "integer"},
      "events": {"type": "array", "items": {"$ref": "#/components/schemas/Event"}},
      "limit": {"type": "integer"},
      "offset": {"type": "integer"}
    }
  },
  "Series": {
    "type": "object",
    "description": "samples, columnar: values.<channel>[i] is the channel at row i (t is a channel, s)",
    "required": ["run_id", "channels", "total_samples", "window_samples", "downsampled", "downsampling", "values"],
    "properties": {
      "run_id": {"type": "integer"},
      "channels": {"type": "array", "items": {"type": "string"}},
      "total_samples": {"type": "integer", "minimum": 0},
      "window_samples": {"type": "integer", "minimum": 0, "description": "samples in [from, to] before downsampling"},
      "downsampled": {"type": "boolean"},
      "downsampling": {"type": "string", "enum": ["none", "minmax"]},
      "values": {"type": "object", "additionalProperties": {"type": "array", "items": {"$ref": "#/components/schemas/Number"}}}
    },
    "examples": [{"run_id": 12, "channels": ["t", "x_e"], "total_samples": 2001, "window_samples": 3, "downsampled": false,
                  "downsampling": "none", "values": {"t": [0, 0.01, 0.02], "x_e": [0.3, 0.2991, "NaN"]}}]
  }
})json",
    // --- scenarios and what starts or changes a run --------------------------------------------
    R"json({
  "TypedPart": {
    "type": "object",
    "description": "a plant, reference or controller: its type (GET /api/catalog lists them) and parameters (the catalog gives each one's schema)",
    "required": ["type"],
    "properties": {"type": {"type": "string"}, "params": {"type": "object"}}
  },
  "Scenario": {
    "type": "object",
    "description": "a whole scenario; GET /api/catalog holds the schema of every plant, reference, disturbance and controller",
    "properties": {
      "name": {"type": "string"},
      "description": {"type": "string"},
      "plant": {"$ref": "#/components/schemas/TypedPart"},
      "reference": {"$ref": "#/components/schemas/TypedPart"},
      "controller": {"$ref": "#/components/schemas/TypedPart"},
      "disturbances": {"type": "array", "items": {"$ref": "#/components/schemas/TypedPart"}},
      "sensor_noise": {"type": "object", "additionalProperties": {"type": "number"}},
      "duration": {"type": "number", "description": "simulated s"},
      "dt": {"type": "number", "description": "integration step, s"},
      "seed": {"type": "integer"},
      "tags": {"$ref": "#/components/schemas/RunTags"},
      "note": {"type": "string", "maxLength": 10000, "description": "POST /api/runs: the run's note (not part of the scenario)"},
      "realtime_factor": {"type": "number", "description": "0: as fast as possible; 1: real time"},
      "record": {"type": "object", "properties": {"rate": {"type": "number", "description": "Hz; 0 every step"}, "channels": {"type": "array", "items": {"type": "string"}}}}
    }
  },
  "Overrides": {
    "type": "object",
    "description": "JSON Pointer (RFC 6901) -> value, applied to the preset or scenario; at most 256",
    "maxProperties": 256,
    "propertyNames": {"maxLength": 512},
    "examples": [{"/duration": 5, "/controller/params/k1": 2}]
  },
  "PresetSource": {
    "type": "object",
    "required": ["preset"],
    "additionalProperties": false,
    "properties": {"preset": {"type": "string", "description": "a shipped or promoted preset"}, "overrides": {"$ref": "#/components/schemas/Overrides"},
                   "name": {"type": "string", "minLength": 1, "maxLength": 200, "description": "the run's name (default: the scenario's)"},
                   "tags": {"$ref": "#/components/schemas/RunTags"}, "note": {"type": "string", "maxLength": 10000}}
  },
  "ScenarioSource": {
    "type": "object",
    "required": ["scenario"],
    "additionalProperties": false,
    "properties": {"scenario": {"$ref": "#/components/schemas/Scenario"}, "overrides": {"$ref": "#/components/schemas/Overrides"},
                   "name": {"type": "string", "minLength": 1, "maxLength": 200, "description": "the run's name (default: the scenario's)"},
                   "tags": {"$ref": "#/components/schemas/RunTags"}, "note": {"type": "string", "maxLength": 10000}}
  },
  "CreateRunRequest": {
    "description": "{\"preset\", \"overrides\"}, {\"scenario\", \"overrides\"}, or a whole scenario (a body with neither preset nor scenario at its top)",
    "anyOf": [
      {"$ref": "#/components/schemas/PresetSource"},
      {"$ref": "#/components/schemas/ScenarioSource"},
      {"allOf": [{"$ref": "#/components/schemas/Scenario"}, {"not": {"anyOf": [{"type": "object", "required": ["preset"], "properties": {"preset": true}}, {"type": "object", "required": ["scenario"], "properties": {"scenario": true}}]}}]}
    ],
    "examples": [{"preset": "kanayama-circle", "overrides": {"/duration": 5, "/controller/params/k1": 2}, "name": "k1 = 2", "tags": ["thesis"]}]
  },
  "Submitted": {
    "type": "object",
    "description": "a run was accepted: it runs or waits for a worker",
    "required": ["id", "status"],
    "properties": {
      "id": {"type": "integer", "minimum": 1},
      "status": {"type": "string", "enum": ["queued", "running"]},
      "source": {"type": "integer", "description": "rerun: the run it repeats"},
      "events_replayed": {"type": "integer", "minimum": 0, "description": "rerun: live parameter changes scheduled again"},
      "tuning": {"type": "integer", "description": "apply: the tuning whose best gains it runs"}
    },
    "examples": [{"id": 12, "status": "running"}]
  },
  "Accepted": {
    "type": "object",
    "description": "a stop or cancel was taken; the object ends within about a control step",
    "required": ["id", "status"],
    "properties": {"id": {"type": "integer"}, "status": {"type": "string", "enum": ["stopping", "cancelling"]}}
  },
  "Deleted": {"type": "object", "required": ["deleted"], "properties": {"deleted": {"type": "integer", "description": "the run id"}}},
  "ParamsRequest": {
    "type": "object",
    "required": ["params"],
    "additionalProperties": false,
    "properties": {"params": {"type": "object", "minProperties": 1, "description": "gain -> value; a cascade nests {\"outer\": {...}} / {\"inner\": {...}}"}},
    "examples": [{"params": {"k1": 2}}]
  },
  "ParamsAccepted": {
    "type": "object",
    "required": ["accepted", "params"],
    "properties": {"accepted": {"const": true}, "params": {"type": "object"}}
  },
  "RerunRequest": {
    "type": "object",
    "additionalProperties": false,
    "properties": {"replay_events": {"type": "boolean", "default": true, "description": "apply the stored params_changed events at their ticks (bit for bit)"}}
  },
  "PromoteRequest": {
    "type": "object",
    "required": ["name"],
    "additionalProperties": false,
    "properties": {
      "name": {"type": "string", "pattern": "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}$"},
      "description": {"type": "string"}
    },
    "examples": [{"name": "kanayama-circle-tuned", "description": "k1 raised live"}]
  },
  "Promoted": {
    "type": "object",
    "required": ["preset", "source_run", "events_applied", "controller"],
    "properties": {
      "preset": {"type": "string"},
      "source_run": {"type": "integer"},
      "events_applied": {"type": "integer", "minimum": 0},
      "controller": {"$ref": "#/components/schemas/TypedPart"}
    }
  }
})json",
    // --- presets, catalog, health, manifest, export --------------------------------------------
    R"json({
  "PresetSummary": {
    "type": "object",
    "required": ["name", "title", "description", "plant", "controller"],
    "properties": {
      "name": {"type": "string"},
      "title": {"type": "string", "description": "the scenario's own name"},
      "description": {"type": "string"},
      "plant": {"type": ["string", "null"], "description": "plant type"},
      "controller": {"type": ["string", "null"], "description": "controller type"},
      "source": {"const": "promoted", "description": "present for presets made by POST /api/runs/{id}/promote"}
    }
  },
  "PresetList": {
    "type": "object",
    "required": ["presets"],
    "properties": {"presets": {"type": "array", "items": {"$ref": "#/components/schemas/PresetSummary"}}}
  },
  "CatalogParameter": {
    "type": "object",
    "description": "one parameter of a catalog entry: its kind, default, bounds and unit",
    "required": ["name", "kind", "description", "unit", "default", "tunable"],
    "properties": {
      "name": {"type": "string"},
      "kind": {"type": "string", "enum": ["real", "integer", "boolean", "choice", "string", "real_array", "object", "object_array", "table"]},
      "description": {"type": "string"},
      "unit": {"type": "string", "description": "\"\" when dimensionless"},
      "default": {},
      "tunable": {"type": "boolean", "description": "may change live (PATCH /api/runs/{id}/params)"},
      "minimum": {"type": "number"}, "maximum": {"type": "number"},
      "exclusive_minimum": {"type": "boolean"}, "exclusive_maximum": {"type": "boolean"},
      "choices": {"type": "array", "items": {"type": "string"}},
      "length": {"type": "integer", "minimum": 0}
    }
  },
  "CatalogEntry": {
    "type": "object",
    "description": "a plant, reference, disturbance or controller type with its parameters",
    "required": ["name", "description", "parameters"],
    "properties": {
      "name": {"type": "string", "description": "the type a scenario names"},
      "description": {"type": "string"},
      "parameters": {"type": "array", "items": {"$ref": "#/components/schemas/CatalogParameter"}},
      "needs": {"type": "object", "description": "controllers: the commands, measures and plants they work with",
                "additionalProperties": {"type": "array", "items": {"type": "string"}}}
    }
  },
  "Catalog": {
    "type": "object",
    "description": "what a scenario may hold, with every parameter's schema (the dashboard builds its forms from it)",
    "required": ["plants", "references", "disturbances", "controllers"],
    "properties": {
      "plants": {"type": "array", "items": {"$ref": "#/components/schemas/CatalogEntry"}},
      "references": {"type": "array", "items": {"$ref": "#/components/schemas/CatalogEntry"}},
      "disturbances": {"type": "array", "items": {"$ref": "#/components/schemas/CatalogEntry"}},
      "controllers": {"type": "array", "items": {"$ref": "#/components/schemas/CatalogEntry"}}
    }
  },
  "OpenApi": {
    "type": "object",
    "description": "this document; its own schema is OpenAPI 3.1's",
    "required": ["openapi", "info", "paths", "components"],
    "properties": {
      "openapi": {"type": "string", "pattern": "^3\\.1\\."},
      "info": {"type": "object"}, "paths": {"type": "object"}, "components": {"type": "object"}
    }
  },
  "Health": {
    "type": "object",
    "required": ["status", "version"],
    "properties": {
      "status": {"const": "ok"},
      "version": {"type": "string"},
      "store": {
        "type": "object",
        "required": ["path", "state", "size_bytes", "max_bytes"],
        "properties": {
          "path": {"type": "string"},
          "state": {"type": "string", "enum": ["ok", "storage_full", "over_size_cap"], "description": "write routes answer 507 unless ok"},
          "size_bytes": {"type": "integer", "minimum": 0, "description": "bytes"},
          "max_bytes": {"type": "integer", "minimum": 0, "description": "bytes; 0: no cap"},
          "writer": {
            "type": "object",
            "required": ["samples_written", "samples_dropped", "events_dropped", "transactions", "failed_transactions", "records_pending", "last_error"],
            "properties": {
              "samples_written": {"type": "integer"}, "samples_dropped": {"type": "integer"}, "events_dropped": {"type": "integer"},
              "transactions": {"type": "integer"}, "failed_transactions": {"type": "integer"}, "records_pending": {"type": "integer"},
              "last_error": {"type": "string"}
            }
          }
        }
      }
    }
  },
  "Manifest": {
    "type": "object",
    "description": "what reproduces the run",
    "required": ["scenario_hash", "seed", "code_version", "solvers", "replayed_from", "events_replayed"],
    "properties": {
      "scenario_hash": {"type": "string", "pattern": "^[0-9a-f]{64}$", "description": "SHA-256 hex of the canonical scenario JSON"},
      "seed": {"type": ["integer", "null"]},
      "code_version": {"type": "string"},
      "solvers": {"type": "object", "additionalProperties": {"type": "string"}, "description": "library and compiler versions"},
      "replayed_from": {"type": ["integer", "null"]},
      "events_replayed": {"type": "integer", "minimum": 0}
    }
  },
  "RunExport": {
    "type": "object",
    "description": "the whole run: record (with scenario, metrics, manifest), every event, every sample (streamed)",
    "required": ["events", "run", "series"],
    "properties": {
      "events": {"type": "array", "items": {"$ref": "#/components/schemas/Event"}},
      "run": {"$ref": "#/components/schemas/RunRecord"},
      "series": {
        "type": "object",
        "required": ["channels", "values"],
        "properties": {
          "channels": {"type": "array", "items": {"type": "string"}},
          "values": {"type": "object", "additionalProperties": {"type": "array", "items": {"$ref": "#/components/schemas/Number"}}}
        }
      }
    }
  }
})json",
    // --- compare, bands, golden runs, checks ---------------------------------------------------
    R"json({
  "Page": {
    "type": "object",
    "required": ["offset", "limit", "total", "returned"],
    "properties": {
      "offset": {"type": "integer", "minimum": 0}, "limit": {"type": "integer", "minimum": 0},
      "total": {"type": "integer", "minimum": 0, "description": "runs in the whole selection"},
      "returned": {"type": "integer", "minimum": 0}
    }
  },
  "Comparison": {
    "type": "object",
    "description": "runs side by side; values[i] belongs to runs[i]",
    "required": ["ids", "runs", "differences", "parameters", "metrics", "common_channels", "baseline", "page"],
    "properties": {
      "ids": {"type": "array", "items": {"type": "integer"}},
      "runs": {"type": "array", "items": {
        "type": "object",
        "required": ["id", "name", "preset", "controller", "status", "seed", "end_time", "sample_count", "wall_seconds", "code_version", "channels", "metrics"],
        "properties": {
          "id": {"type": "integer"}, "name": {"type": "string"}, "preset": {"type": ["string", "null"]},
          "controller": {"type": "string"}, "status": {"$ref": "#/components/schemas/RunStatus"},
          "seed": {"type": ["integer", "null"]}, "end_time": {"type": ["number", "null"]},
          "sample_count": {"type": "integer"}, "wall_seconds": {"type": ["number", "null"]},
          "code_version": {"type": "string"}, "channels": {"type": "array", "items": {"type": "string"}},
          "metrics": {"$ref": "#/components/schemas/MetricTree"},
          "golden": {"type": "boolean", "description": "present when the runs share a preset that has a golden run"}
        }
      }},
      "differences": {"type": "array", "items": {"type": "object", "required": ["pointer", "values"],
        "properties": {"pointer": {"type": "string"}, "values": {"type": "array", "description": "null: absent in that run"}}}},
      "parameters": {"type": "array", "items": {"type": "object", "required": ["pointer", "values", "numeric", "differs"],
        "properties": {"pointer": {"type": "string"}, "values": {"type": "array"}, "numeric": {"type": "boolean"}, "differs": {"type": "boolean"}}}},
      "metrics": {"type": "array", "items": {"type": "object", "required": ["pointer", "values", "best", "better", "differs"],
        "properties": {
          "pointer": {"type": "string"},
          "values": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
          "best": {"type": ["integer", "null"], "description": "index into runs of the lowest finite value"},
          "better": {"const": "lower"}, "differs": {"type": "boolean"}}}},
      "common_channels": {"type": "array", "items": {"type": "string"}},
      "baseline": {"anyOf": [{"type": "null"}, {"type": "object", "required": ["preset", "run_id"], "properties": {"preset": {"type": "string"}, "run_id": {"type": "integer"}}}]},
      "page": {"$ref": "#/components/schemas/Page"}
    }
  },
  "Bands": {
    "type": "object",
    "description": "Monte Carlo band of one channel on a common time grid: mean, 95 % confidence band of the mean, min, max",
    "required": ["channel", "n", "t", "count", "mean", "lower", "upper", "min", "max", "confidence", "page"],
    "properties": {
      "channel": {"type": "string"},
      "n": {"type": "integer", "minimum": 0, "description": "runs"},
      "t": {"type": "array", "items": {"type": "number"}, "description": "simulated time, s"},
      "count": {"type": "array", "items": {"type": "integer"}, "description": "runs that reached each time"},
      "mean": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
      "lower": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
      "upper": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
      "min": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
      "max": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}},
      "confidence": {"type": "number"},
      "page": {"$ref": "#/components/schemas/Page"}
    }
  },
  "CompareSeries": {
    "type": "object",
    "description": "the samples of every selected run, each as GET /api/runs/{id}/series's values (t first)",
    "required": ["max_points", "runs", "page"],
    "properties": {
      "max_points": {"type": "integer"},
      "runs": {"type": "array", "items": {"type": "object", "required": ["id", "values", "missing", "total_samples", "downsampled"],
        "properties": {"id": {"type": "integer"},
          "values": {"type": "object", "additionalProperties": {"type": "array", "items": {"$ref": "#/components/schemas/NullableNumber"}}},
          "missing": {"type": "array", "items": {"type": "string"}, "description": "asked channels this run did not record"},
          "total_samples": {"type": "integer"}, "downsampled": {"type": "boolean"}}}},
      "page": {"$ref": "#/components/schemas/Page"}
    }
  },
  "Golden": {
    "type": "object",
    "required": ["preset", "run_id"],
    "properties": {
      "preset": {"type": "string"},
      "run_id": {"type": ["integer", "null"], "description": "null after DELETE"},
      "set_at_ms": {"type": "integer", "description": "Unix time, ms (GET only)"}
    }
  },
  "GoldenList": {
    "type": "object",
    "required": ["golden"],
    "properties": {"golden": {"type": "array", "items": {"$ref": "#/components/schemas/Golden"}}}
  },
  "GoldenRequest": {
    "type": "object",
    "required": ["run_id"],
    "additionalProperties": false,
    "properties": {"run_id": {"type": "integer", "minimum": 1, "description": "an ended run"}},
    "examples": [{"run_id": 12}]
  },
  "Tolerance": {
    "type": "object",
    "additionalProperties": false,
    "properties": {
      "abs": {"type": "number", "minimum": 0}, "rel": {"type": "number", "minimum": 0},
      "time": {"type": "number", "minimum": 0, "description": "s"}
    }
  },
  "CheckRequest": {
    "type": "object",
    "additionalProperties": false,
    "properties": {
      "baseline": {"type": "integer", "minimum": 1, "description": "default: the golden run of the run's preset"},
      "default": {"$ref": "#/components/schemas/Tolerance"},
      "channels": {"type": "object", "additionalProperties": {"$ref": "#/components/schemas/Tolerance"}},
      "metrics": {"type": "object", "additionalProperties": {"$ref": "#/components/schemas/Tolerance"}, "description": "by flattened JSON pointer"},
      "only_listed": {"type": "boolean", "default": false}
    },
    "examples": [{"default": {"abs": 1e-9, "rel": 1e-9, "time": 0}, "channels": {"x": {"abs": 0.001}}}]
  },
  "CheckReport": {
    "type": "object",
    "description": "200 whether the run passes or not: test .pass",
    "required": ["pass", "run_id", "baseline", "channels", "metrics", "failed_channels", "failed_metrics"],
    "properties": {
      "pass": {"type": "boolean"},
      "run_id": {"type": "integer"},
      "baseline": {"type": "integer"},
      "channels": {"type": "array", "items": {"type": "object", "required": ["channel", "pass", "compared", "max_error", "first_violation"],
        "properties": {
          "channel": {"type": "string"}, "pass": {"type": "boolean"}, "compared": {"type": "integer"},
          "max_error": {"$ref": "#/components/schemas/Number"},
          "first_violation": {"anyOf": [{"type": "null"}, {"type": "object", "required": ["reason"], "properties": {
            "reason": {"type": "string", "enum": ["value", "ended", "missing"]}, "t": {"type": ["number", "null"]},
            "value": {"$ref": "#/components/schemas/Number"}, "baseline": {"$ref": "#/components/schemas/Number"},
            "allowed": {"$ref": "#/components/schemas/Number"}, "message": {"type": "string"}}}]},
          "tolerance": {"$ref": "#/components/schemas/Tolerance"}}}},
      "metrics": {"type": "array", "items": {"type": "object", "required": ["pointer", "pass", "value", "baseline", "allowed"],
        "properties": {"pointer": {"type": "string"}, "pass": {"type": "boolean"}, "value": {"$ref": "#/components/schemas/NullableNumber"},
                       "baseline": {"$ref": "#/components/schemas/NullableNumber"}, "allowed": {"$ref": "#/components/schemas/NullableNumber"}}}},
      "failed_channels": {"type": "array", "items": {"type": "string"}},
      "failed_metrics": {"type": "array", "items": {"type": "string"}}
    }
  }
})json",
    // --- batches and tunings -------------------------------------------------------------------
    R"json({
  "Source": {
    "description": "a batch's or tuning's base scenario",
    "anyOf": [{"$ref": "#/components/schemas/PresetSource"}, {"$ref": "#/components/schemas/ScenarioSource"}]
  },
  "BatchParameter": {
    "type": "object",
    "required": ["pointer"],
    "properties": {
      "pointer": {"type": "string", "description": "a value of the base scenario"},
      "values": {"type": "array"},
      "min": {"type": "number"}, "max": {"type": "number"},
      "steps": {"type": "integer", "minimum": 1},
      "scale": {"type": "string", "enum": ["linear", "log"]},
      "integer": {"type": "boolean"}
    }
  },
  "BatchSpec": {
    "type": "object",
    "description": "base scenario x grid | random | lhs | list over declared parameters x seeds; members at most 10000",
    "required": ["base"],
    "properties": {
      "name": {"type": "string", "minLength": 1, "maxLength": 200},
      "base": {"$ref": "#/components/schemas/Source"},
      "mode": {"type": "string", "enum": ["grid", "random", "lhs", "list"]},
      "parameters": {"type": "array", "maxItems": 32, "items": {"$ref": "#/components/schemas/BatchParameter"}},
      "samples": {"type": "integer", "minimum": 1},
      "seed": {"type": "integer"},
      "points": {"type": "array", "items": {"type": "object"}},
      "seeds": {"anyOf": [{"type": "array", "items": {"type": "integer"}},
                          {"type": "object", "required": ["first", "count"], "properties": {"first": {"type": "integer"}, "count": {"type": "integer", "minimum": 1}}}]},
      "max_parallel": {"type": "integer", "minimum": 1}
    },
    "examples": [{"name": "k1 sweep", "base": {"preset": "kanayama-circle", "overrides": {"/duration": 2}}, "mode": "grid",
                  "parameters": [{"pointer": "/controller/params/k1", "values": [0.5, 1, 2]}], "seeds": {"first": 1, "count": 2}}]
  },
  "BatchCreated": {
    "type": "object",
    "required": ["id", "status", "total"],
    "properties": {"id": {"type": "integer"}, "status": {"const": "running"}, "total": {"type": "integer", "description": "members"}},
    "examples": [{"id": 7, "status": "running", "total": 6}]
  },
  "DriveStatus": {"type": "string", "enum": ["running", "finished", "cancelled", "interrupted", "failed"]},
  "Batch": {
    "type": "object",
    "required": ["id", "kind", "name", "status", "message", "created_at_ms", "ended_at_ms", "spec", "progress", "statuses"],
    "properties": {
      "id": {"type": "integer"}, "kind": {"const": "batch"}, "name": {"type": "string"},
      "status": {"$ref": "#/components/schemas/DriveStatus"}, "message": {"type": "string"},
      "created_at_ms": {"type": "integer"}, "ended_at_ms": {"type": ["integer", "null"]},
      "spec": {"$ref": "#/components/schemas/BatchSpec"},
      "progress": {"type": "object", "required": ["total", "done", "failed", "running", "queued", "fraction", "eta_seconds"],
        "properties": {"total": {"type": "integer"}, "done": {"type": "integer"}, "failed": {"type": "integer"},
                       "running": {"type": "integer"}, "queued": {"type": "integer"},
                       "fraction": {"type": "number", "minimum": 0, "maximum": 1},
                       "eta_seconds": {"type": ["number", "null"], "description": "s; null before a member ended"}}},
      "statuses": {"type": "object", "additionalProperties": {"type": "integer"}, "description": "members per status"},
      "members": {"type": "array", "description": "absent with ?members=0", "items": {"type": "object",
        "required": ["index", "run_id", "status", "values", "seed", "wall_seconds"],
        "properties": {"index": {"type": "integer"}, "run_id": {"type": ["integer", "null"]}, "status": {"type": "string"},
                       "values": {"type": "object"}, "seed": {"type": ["integer", "null"]}, "wall_seconds": {"type": ["number", "null"]}}}}
    }
  },
  "BatchList": {
    "type": "object",
    "required": ["batches", "limit", "offset"],
    "properties": {"batches": {"type": "array", "items": {"$ref": "#/components/schemas/Batch"}}, "limit": {"type": "integer"}, "offset": {"type": "integer"}}
  },
  "TuningSpec": {
    "type": "object",
    "required": ["base", "gains", "objective"],
    "properties": {
      "name": {"type": "string", "minLength": 1, "maxLength": 200},
      "base": {"$ref": "#/components/schemas/Source"},
      "gains": {"type": "array", "minItems": 1, "items": {"type": "object", "required": ["pointer", "min", "max"],
        "properties": {"pointer": {"type": "string"}, "min": {"type": "number"}, "max": {"type": "number"}, "initial": {"type": "number"}}}},
      "objective": {"type": "object", "required": ["terms"], "properties": {
        "terms": {"type": "array", "minItems": 1, "items": {"type": "object", "required": ["metric"],
          "properties": {"metric": {"type": "string", "description": "flattened JSON pointer into the metrics"}, "weight": {"type": "number"}}}},
        "seeds": {"type": "array", "items": {"type": "integer"}},
        "penalty": {"type": "number", "description": "score of a trial whose run does not finish (default 1e9)"}}},
      "algorithm": {"type": "string", "enum": ["bobyqa", "cobyla", "neldermead", "sbplx", "direct", "direct_l", "crs2"]},
      "budget": {"type": "object", "properties": {"trials": {"type": "integer", "minimum": 1}, "seconds": {"type": "number", "exclusiveMinimum": 0}}},
      "seed": {"type": "integer"}
    },
    "examples": [{"name": "kanayama tune", "base": {"preset": "kanayama-circle", "overrides": {"/duration": 2}},
                  "gains": [{"pointer": "/controller/params/k1", "min": 0.1, "max": 10}],
                  "objective": {"terms": [{"metric": "/errors/position_error/itae", "weight": 1}]},
                  "algorithm": "bobyqa", "budget": {"trials": 4}}]
  },
  "TuningCreated": {
    "type": "object",
    "required": ["id", "status"],
    "properties": {"id": {"type": "integer"}, "status": {"const": "running"}}
  },
  "Trial": {
    "type": "object",
    "required": ["index", "gains", "objective", "run_ids"],
    "properties": {
      "index": {"type": "integer"}, "gains": {"type": "object", "additionalProperties": {"type": "number"}},
      "objective": {"type": ["number", "null"]}, "status": {"type": "string"},
      "run_ids": {"type": "array", "items": {"type": "integer"}},
      "best_so_far": {"type": ["number", "null"]}
    }
  },
  "Tuning": {
    "type": "object",
    "required": ["id", "kind", "name", "status", "message", "created_at_ms", "ended_at_ms", "spec", "trial_count", "best", "initial", "improvement"],
    "properties": {
      "id": {"type": "integer"}, "kind": {"const": "tuning"}, "name": {"type": "string"},
      "status": {"$ref": "#/components/schemas/DriveStatus"}, "message": {"type": "string"},
      "created_at_ms": {"type": "integer"}, "ended_at_ms": {"type": ["integer", "null"]},
      "spec": {"$ref": "#/components/schemas/TuningSpec"},
      "trial_count": {"type": "integer"},
      "trials": {"type": "array", "items": {"$ref": "#/components/schemas/Trial"}, "description": "GET /api/tunings/{id} only"},
      "best": {"anyOf": [{"type": "null"}, {"$ref": "#/components/schemas/Trial"}]},
      "initial": {"anyOf": [{"type": "null"}, {"type": "object", "required": ["objective", "gains"], "properties": {"objective": {"type": "number"}, "gains": {"type": "object"}}}]},
      "improvement": {"type": ["number", "null"], "description": "1 - best / initial"}
    }
  },
  "TuningList": {
    "type": "object",
    "required": ["tunings", "limit", "offset"],
    "properties": {"tunings": {"type": "array", "items": {"$ref": "#/components/schemas/Tuning"}}, "limit": {"type": "integer"}, "offset": {"type": "integer"}}
  }
})json",
    // --- studies (issue 16; server/api/study_handlers.cc, docs/studies.md) -----------------------
    R"json({
  "StudyRequest": {
    "type": "object",
    "required": ["name"],
    "additionalProperties": false,
    "properties": {
      "name": {"type": "string", "pattern": "^[a-z0-9-]{1,64}$", "description": "a study file's name (GET /api/studies)"},
      "reduced": {"type": "boolean", "default": false, "description": "CI's version: fewer seeds, a coarser grid"},
      "executor": {"type": "string", "enum": ["local", "slurm"], "default": "local"}
    },
    "examples": [{"name": "p000-kanayama-rms", "reduced": true}]
  },
  "StudyCreated": {
    "type": "object",
    "required": ["id", "status", "batch_ids", "total"],
    "properties": {"id": {"type": "integer"}, "status": {"const": "running"},
                   "batch_ids": {"type": "array", "items": {"type": "integer"}, "description": "one batch per runs group"},
                   "total": {"type": "integer", "description": "runs of all groups"}}
  },
  "Verdict": {"type": "string", "enum": ["reproduced", "not_reproduced", "unverifiable"]},
  "Study": {
    "type": "object",
    "required": ["id", "name", "reduced", "status", "message", "created_at_ms", "ended_at_ms", "batch_ids", "verdict", "progress"],
    "properties": {
      "id": {"type": "integer"}, "name": {"type": "string"}, "reduced": {"type": "boolean"},
      "status": {"$ref": "#/components/schemas/DriveStatus"}, "message": {"type": "string"},
      "created_at_ms": {"type": "integer"}, "ended_at_ms": {"type": ["integer", "null"]},
      "batch_ids": {"type": "array", "items": {"type": "integer"}},
      "verdict": {"anyOf": [{"$ref": "#/components/schemas/Verdict"}, {"type": "null"}]},
      "progress": {"type": "object", "required": ["done", "failed", "running", "total", "fraction"],
        "properties": {"done": {"type": "integer"}, "failed": {"type": "integer"}, "running": {"type": "integer"},
                       "total": {"type": "integer"}, "fraction": {"type": "number", "minimum": 0, "maximum": 1}}},
      "report": {"type": "object", "description": "report.json once ended (docs/studies.md): verdicts with statistics, per-group summaries, per-member values"},
      "files": {"type": "array", "items": {"type": "string"}, "description": "GET /api/studies/{id}/files/{file}"}
    }
  },
  "StudyCatalog": {
    "type": "object",
    "required": ["studies", "directory"],
    "properties": {
      "directory": {"type": "string"},
      "studies": {"type": "array", "items": {"type": "object", "required": ["name"], "properties": {
        "name": {"type": "string"}, "paper": {"type": "string"}, "title": {"type": "string"}, "claim": {"type": "string"},
        "where": {"type": "string"}, "preset_claim": {"type": "string"}, "paper_values": {"type": "array"},
        "verdicts": {"type": "array"}, "runs": {"type": "integer"}, "has_reduced": {"type": "boolean"},
        "running_id": {"type": ["integer", "null"]},
        "error": {"type": "string", "description": "why the file does not load"},
        "last": {"type": "object", "description": "the newest full run with a report"},
        "last_reduced": {"type": "object", "description": "the newest reduced run with a report"}}}}
    }
  },
  "StudyFile": {"type": "string", "description": "report.md (text/markdown), report.tex (application/x-tex), report.json or a figure (image/svg+xml)"}
})json",
};

json MergedPieces() {
  json schemas = json::object();
  for (std::string_view piece : kPieces) schemas.update(json::parse(piece));
  return schemas;
}

}  // namespace

const json& OpenApiSchemas() {
  static const json schemas = MergedPieces();
  return schemas;
}

}  // namespace wmrlab
