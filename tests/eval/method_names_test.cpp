// Method names: display names, families (§5.3) and the report order, all read from the method
// registry (a name that is not registered is Other and reported last).
#include "f1ope/eval/method_names.hpp"

#include <gtest/gtest.h>

#include "f1ope/eval/registry.hpp"

using namespace f1ope::eval;

TEST(MethodNames, DisplayNames) {
  EXPECT_EQ(method_display_name("pdwis-c"), "PDWIS(C)");
  EXPECT_EQ(method_display_name("pdwis-mean"), "PDWIS(Mean)");
  EXPECT_EQ(method_display_name("tpdwis"), "TPDWIS");
  EXPECT_EQ(method_display_name("dr-tpdwis"), "DR-TPDWIS");
  EXPECT_EQ(method_display_name("nm-mse5"), "NM(MSE)(5)");
  EXPECT_EQ(method_display_name("dm-ll"), "DM(LL)");
  EXPECT_EQ(method_display_name("adm5"), "ADM(5)");
  EXPECT_EQ(method_display_name("fqe-dd"), "FQE-DD");
  EXPECT_EQ(method_display_name("simulation"), "Simulation");
  EXPECT_EQ(method_display_name("my-new-method"), "my-new-method");
}

TEST(MethodNames, Families) {
  EXPECT_EQ(family_of("simulation"), Family::kSimulation);
  for (const char* m : {"nm-mse", "nm-ll", "dm-mse", "dm-ll", "am", "adm", "nm-mse5", "am5", "dm-ll5", "adm5", "mb"})
    EXPECT_EQ(family_of(m), Family::kModelBased) << m;
  for (const char* m : {"fqe-l2", "fqe-dd", "fqe"}) EXPECT_EQ(family_of(m), Family::kFqe) << m;
  for (const char* m : {"is", "pdis", "wis", "phwis", "hphwis", "pdwis-c", "pdwis-mean", "pdwis-zero", "tpdwis"})
    EXPECT_EQ(family_of(m), Family::kIs) << m;
  for (const char* m : {"dr-is", "dr-pdis", "dr-wis", "dr-tpdwis"}) EXPECT_EQ(family_of(m), Family::kDr) << m;
  for (const char* m : {"dm-mse3", "fqe-x", "tpdwis2", "", "simulation2"}) EXPECT_EQ(family_of(m), Family::kOther) << m;
  EXPECT_EQ(family_name(Family::kModelBased), "Model-based");
  EXPECT_EQ(family_name(Family::kOther), "Other");
}

TEST(MethodNames, ReportOrderIsFamilyThenNamesOrderThenAppearance) {
  const std::vector<std::string> in = {"zz", "tpdwis", "dr-is", "adm5", "dm-x", "is", "nm-mse", "simulation",
                                       "fqe-dd", "fqe-l2", "aa", "is"};
  const std::vector<std::string> want = {"simulation", "nm-mse", "adm5", "fqe-l2", "fqe-dd", "is",
                                         "tpdwis",     "dr-is",  "zz",   "dm-x",   "aa"};
  EXPECT_EQ(report_method_order(in), want);
  EXPECT_EQ(canonical_method_index("simulation"), 0);
  EXPECT_EQ(canonical_method_index("dr-tpdwis"), static_cast<int>(registered_methods().size()) - 1);
  EXPECT_EQ(canonical_method_index("adm5"), 10);
  EXPECT_EQ(canonical_method_index("zz"), -1);
}
