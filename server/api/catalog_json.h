#pragma once
// The catalog the dashboard builds its forms from: every registered plant, reference,
// disturbance and controller with its description and parameter schema (the registries of
// sim/catalog.h and controllers/controller_catalog.h, serialised). Kept apart from the API handlers so a
// program that serves no catalog does not link the registries.

#include <nlohmann/json.hpp>

namespace wmrlab {

// {"plants": [...], "references": [...], "disturbances": [...], "controllers": [...]}, each entry
// {name, description, parameters}. Built once: the registries are fixed after start-up.
const nlohmann::json& BuiltInCatalog();

}  // namespace wmrlab
