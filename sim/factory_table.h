#pragma once
// Name -> factory tables with each entry's parameter declaration: the catalogs of plants,
// references and disturbances (sim/catalog.h) and of controllers (controllers/controller_catalog.h).
// The catalog the dashboard builds its forms from is these tables serialised.
//
// A module contributes entries by value (e.g. `PlantCatalog::Entry UnicyclePlantEntry()` in
// sim/unicycle_plant.h); the catalog's .cc lists them, one line each.

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/parameters.h"
#include "sim/validation.h"

namespace wmrlab {

// The Declaration of a table whose entries declare nothing beyond their parameters.
struct NothingDeclared {
  nlohmann::json ToJson() const { return nullptr; }
};

template <typename Product, typename Declaration, typename... Context>
class FactoryTable {
 public:
  // Builds from parameters that the entry's resolve returned (already checked).
  using Make = std::function<std::unique_ptr<Product>(const nlohmann::json& params, Context... context)>;
  // Checks the raw params beyond the schema (nested objects, cross-field rules) and returns them
  // resolved.
  using Resolve = std::function<nlohmann::json(const nlohmann::json& params, const std::string& pointer,
                                               ValidationIssues& issues)>;

  struct Entry {
    Entry() = default;
    Entry(std::string entry_name, std::string entry_description, ParameterSchema entry_schema, Make entry_make,
          Resolve entry_resolve = nullptr, Declaration entry_declares = {})
        : name(std::move(entry_name)), description(std::move(entry_description)), schema(std::move(entry_schema)),
          make(std::move(entry_make)), resolve(std::move(entry_resolve)), declares(std::move(entry_declares)) {}

    std::string name;
    std::string description;  // one paragraph: what it is, which paper and equation
    ParameterSchema schema;
    Make make;
    Resolve resolve;  // optional; null means schema.Resolve
    Declaration declares;  // what the table's checks read about the entry (controllers: their needs)
  };

  // The Make of a type constructed as T(params, context...).
  template <typename T>
  static Make Constructor() {
    return [](const nlohmann::json& params, Context... context) -> std::unique_ptr<Product> {
      return std::make_unique<T>(params, context...);
    };
  }

  FactoryTable() = default;
  explicit FactoryTable(std::vector<Entry> entries) {
    for (auto& entry : entries) Add(std::move(entry));
  }

  void Add(Entry entry) {
    std::string name = entry.name;
    entries_.insert_or_assign(std::move(name), std::move(entry));
  }
  const Entry* Find(const std::string& name) const {
    auto it = entries_.find(name);
    return it == entries_.end() ? nullptr : &it->second;
  }
  const std::map<std::string, Entry>& entries() const { return entries_; }

  std::string Names() const {
    std::string names;
    for (const auto& [name, entry] : entries_) names += (names.empty() ? "" : ", ") + name;
    return names;
  }

  // Checks {"type": ..., "params": {...}} at `pointer`; returns {"type", "params" (resolved)},
  // or null when the type is unknown. Issues are recorded, never thrown.
  nlohmann::json ResolveSpec(const nlohmann::json& spec, const std::string& pointer, ValidationIssues& issues) const {
    if (!spec.is_object()) {
      issues.Add(pointer, "must be an object {\"type\": ..., \"params\": {...}}", &spec);
      return nullptr;
    }
    for (const auto& [key, value] : spec.items()) {
      if (key != "type" && key != "params")
        issues.Add(pointer + "/" + PointerToken(key), "is not a known key (known: type, params)");
    }
    auto type_it = spec.find("type");
    if (type_it == spec.end()) {
      issues.Add(pointer + "/type", "is required (one of: " + Names() + ")");
      return nullptr;
    }
    if (!type_it->is_string()) {
      issues.Add(pointer + "/type", "must be a string (one of: " + Names() + ")", &*type_it);
      return nullptr;
    }
    const Entry* entry = Find(type_it->template get<std::string>());
    if (!entry) {
      issues.Add(pointer + "/type", "must be one of: " + Names(), &*type_it);
      return nullptr;
    }
    auto params_it = spec.find("params");
    const nlohmann::json params = params_it == spec.end() ? nlohmann::json(nullptr) : *params_it;
    nlohmann::json resolved = entry->resolve ? entry->resolve(params, pointer + "/params", issues)
                                             : entry->schema.Resolve(params, pointer + "/params", issues);
    return {{"type", entry->name}, {"params", std::move(resolved)}};
  }

  // [{name, description, parameters}, ...], with "needs" where the entry declares any.
  nlohmann::json CatalogJson() const {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& [name, entry] : entries_) {
      nlohmann::json item = {{"name", name}, {"description", entry.description}, {"parameters", entry.schema.ToJson()}};
      nlohmann::json declared = entry.declares.ToJson();
      if (!declared.is_null()) item["needs"] = std::move(declared);
      out.push_back(std::move(item));
    }
    return out;
  }

 private:
  std::map<std::string, Entry> entries_;
};

}  // namespace wmrlab
