#pragma once
// The live-tuning half of a Controller whose tunables are exactly its schema's `tunable`
// parameters: ValidateChanges reads only the immutable schema (the I/O thread calls it while the
// loop may be applying changes to params_, so it must not touch params_); ApplyChanges, on the
// simulation thread, merges the validated changes into params_ and has the controller re-read
// its tunables. Controllers with nested parts (cascade) implement the two halves themselves.

#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "sim/controller.h"
#include "sim/parameters.h"

namespace wmrlab {

class SchemaTunedController : public Controller {
 public:
  nlohmann::json parameters() const final { return params_; }

  ValidationIssues ValidateChanges(const nlohmann::json& changes, const std::string& pointer) const final {
    ValidationIssues issues;
    schema_.ApplyChanges(nlohmann::json::object(), changes, pointer, issues);
    return issues;
  }

  void ApplyChanges(const nlohmann::json& changes) final {
    ValidationIssues issues;  // empty: the changes passed ValidateChanges
    params_ = schema_.ApplyChanges(params_, changes, "", issues);
    ReadTunables();
  }

 protected:
  // `schema` must outlive the controller (the controllers' schemas are function-local statics).
  SchemaTunedController(const ParameterSchema& schema, nlohmann::json params)
      : params_(std::move(params)), schema_(schema) {}

  // Re-reads the tunable parameters from params_ into the controller's working members.
  virtual void ReadTunables() = 0;

  nlohmann::json params_;  // the resolved parameters in force

 private:
  const ParameterSchema& schema_;
};

}  // namespace wmrlab
