// Benchmark method names and families (issue 8; names fixed for the team, §5.3 families).
// Registry names -> thesis display names ("pdwis-c" -> "PDWIS(C)"), and the family of each:
//   Simulation {simulation}; Model-based {nm-*, dm-*, am, adm, am5, adm5 (ensembles of 5)};
//   FQE {fqe-*}; IS {is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis};
//   DR {dr-*}; every other name -> Other.
// Report order: families in the order above, within a family the canonical names order
// (simulation; nm-mse, nm-ll, dm-mse, dm-ll, am, adm, nm-mse5, am5, dm-ll5, adm5; fqe-l2, fqe-dd;
// is ... tpdwis; dr-is, dr-pdis, dr-wis, dr-tpdwis), names not in that list after the known
// ones of their family, in first-appearance order.
#pragma once

#include <string>
#include <vector>

namespace f1ope::eval {

enum class Family { kSimulation = 0, kModelBased, kFqe, kIs, kDr, kOther };
constexpr int kNumFamilies = 6;

/// "Simulation", "Model-based", "FQE", "IS", "DR", "Other".
std::string family_name(Family f);
/// Family of a registry method name (rules in the file comment).
Family family_of(const std::string& method);
/// Thesis-style display name ("pdwis-c" -> "PDWIS(C)", "nm-mse5" -> "NM(MSE)(5)"); unknown names
/// are returned unchanged.
std::string method_display_name(const std::string& method);
/// Position in the canonical order (names.md); -1 for names not in it.
int canonical_method_index(const std::string& method);
/// Distinct names of `methods` in report order (family, then canonical order, then appearance).
std::vector<std::string> report_method_order(const std::vector<std::string>& methods);

}  // namespace f1ope::eval
