// Benchmark method families (§5.3) and the views of a method name the reports use: family,
// display name ("pdwis-c" -> "PDWIS(C)") and report order (families in the enum's order, within a
// family the registered order). All come from the method registry (registry.hpp); a name that is
// not registered is family Other, displayed unchanged, reported after the registered ones.
#pragma once

#include <string>
#include <vector>

namespace f1ope::eval {

enum class Family { kSimulation = 0, kModelBased, kFqe, kIs, kDr, kOther };
constexpr int kNumFamilies = 6;

/// "Simulation", "Model-based", "FQE", "IS", "DR", "Other".
std::string family_name(Family f);
/// Family of a registered method name (Other when not registered).
Family family_of(const std::string& method);
/// Thesis-style display name ("pdwis-c" -> "PDWIS(C)", "nm-mse5" -> "NM(MSE)(5)"); unknown names
/// are returned unchanged.
std::string method_display_name(const std::string& method);
/// Position in the registry's report order; -1 for names that are not registered.
int canonical_method_index(const std::string& method);
/// Distinct names of `methods` in report order (family, then canonical order, then appearance).
std::vector<std::string> report_method_order(const std::vector<std::string>& methods);

}  // namespace f1ope::eval
