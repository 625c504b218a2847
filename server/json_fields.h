#pragma once
// Small checks shared by the parsers of request documents (batches, tunings): unknown keys and
// non-negative integers, each problem recorded with its JSON Pointer.

#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

// Records "<at>/<key>: is not a known field (known: ...)" for every key of `object` not in `known`.
void RequireKnownFields(const nlohmann::json& object, const std::string& at, std::initializer_list<const char*> known,
                        ValidationIssues& issues);

// 7 written in C++ is a signed JSON integer, "7" parsed from text an unsigned one: both count.
bool IsNonNegativeInteger(const nlohmann::json& value);

}  // namespace wmrlab
