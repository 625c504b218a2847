#pragma once
// Name -> factory tables with each entry's parameter declaration. Plants, references and
// disturbances register in sim/catalog.cc, controllers in controllers/controller_catalog.cc; the catalog
// the dashboard builds its forms from is these tables serialised.

#include <functional>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/parameters.h"
#include "sim/validation.h"

namespace wmrlab {

template <typename Product, typename... Context>
class Registry {
 public:
  struct Entry {
    std::string name;
    std::string description;  // one paragraph: what it is, which paper and equation
    ParameterSchema schema;
    // Builds from parameters that Resolve() returned (already checked).
    std::function<std::unique_ptr<Product>(const nlohmann::json& params, Context... context)> make;
    // Optional: checks the raw params beyond the schema (nested objects, cross-field rules) and
    // returns them resolved. Defaults to schema.Resolve.
    std::function<nlohmann::json(const nlohmann::json& params, const std::string& pointer,
                                 ValidationIssues& issues)>
        resolve;
  };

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

  nlohmann::json CatalogJson() const {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& [name, entry] : entries_)
      out.push_back({{"name", name}, {"description", entry.description}, {"parameters", entry.schema.ToJson()}});
    return out;
  }

 private:
  std::map<std::string, Entry> entries_;
};

}  // namespace wmrlab
