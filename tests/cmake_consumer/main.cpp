// A downstream project: uses the installed f1ope package through find_package(f1ope).
#include <f1ope/f1ope.hpp>
#include <iostream>

int main() {
  f1ope::Rng rng(42);
  const double u = rng.uniform();
  std::cout << "f1ope " << f1ope::version() << " uniform=" << u << "\n";
  return (u >= 0.0 && u < 1.0) ? 0 : 1;
}
