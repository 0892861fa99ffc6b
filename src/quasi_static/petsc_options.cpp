#include "quasi_static/petsc_options.hpp"

#include <petscksp.h>

#include <algorithm>
#include <cctype>
#include <set>

#include <fmt/format.h>

#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

namespace {

// Options PETSc reads only at a set-up, a factorisation or by itself: not checked here.
bool read_later(const std::string& name) {
  static const char* const prefixes[] = {"mg_levels_", "mg_coarse_", "mat_", "matptap_",
                                         "matmatmult_", "matproduct_", "log_", "info", "malloc",
                                         "memory_", "options_", "on_error_", "history", "help"};
  return std::any_of(std::begin(prefixes), std::end(prefixes),
                     [&](const char* p) { return name.rfind(p, 0) == 0; });
}

std::string reason(PetscErrorCode rc) {
  const char* text = nullptr;
  PetscErrorMessage(rc, &text, nullptr);
  return text ? text : fmt::format("error code {}", static_cast<int>(rc));
}

/// Makes the KSP and PC of `method` from `opts`; "" or PETSc's reason for refusing. (A refused
/// value makes PETSc return from inside a SetFromOptions without freeing what it had allocated
/// there, some 32 bytes: that is PETSc's, and kept out of the leak report.)
std::string configure(const std::string& method, PetscOptions opts) {
  [[maybe_unused]] const LeakCheckOff off;
  KSP ksp = nullptr;
  PC pc = nullptr;
  PetscErrorCode rc = KSPCreate(PETSC_COMM_SELF, &ksp);
  if (!rc) rc = PetscObjectSetOptions(reinterpret_cast<PetscObject>(ksp), opts);
  if (!rc) rc = KSPSetType(ksp, KSPCG);
  if (!rc) rc = KSPSetFromOptions(ksp);
  // The preconditioner: the factor's, or the multigrid inside the constrained shell.
  if (!rc) rc = PCCreate(PETSC_COMM_SELF, &pc);
  if (!rc) rc = PetscObjectSetOptions(reinterpret_cast<PetscObject>(pc), opts);
  if (!rc) {
    if (method == "cholesky") {
      rc = PCSetType(pc, PCCHOLESKY);
      if (!rc) rc = PCFactorSetMatSolverType(pc, MATSOLVERMUMPS);
    } else if (method == "cg-gamg") {
      rc = PCSetType(pc, PCGAMG);
    } else {
      rc = PCSetType(pc, PCHYPRE);
      if (!rc) rc = PCHYPRESetType(pc, "boomeramg");
    }
  }
  if (!rc) rc = PCSetFromOptions(pc);
  if (pc) PCDestroy(&pc);
  if (ksp) KSPDestroy(&ksp);
  return rc ? reason(rc) : std::string();
}

/// The options one by one: each name with its value, if it has one.
std::vector<std::string> split(const std::string& options) {
  std::vector<std::string> tokens, out;
  std::size_t at = 0;
  while ((at = options.find_first_not_of(" \t\n", at)) != std::string::npos) {
    const std::size_t end = std::min(options.find_first_of(" \t\n", at), options.size());
    tokens.push_back(options.substr(at, end - at));
    at = end;
  }
  auto is_name = [](const std::string& t) {
    return t.size() > 1 && t[0] == '-' && (std::isalpha(static_cast<unsigned char>(t[1])) != 0);
  };
  for (std::size_t k = 0; k < tokens.size(); ++k) {
    std::string one = tokens[k];
    if (is_name(tokens[k]) && k + 1 < tokens.size() && !is_name(tokens[k + 1])) one += " " + tokens[++k];
    out.push_back(one);
  }
  return out;
}

}  // namespace

std::string petsc_options_error(const std::string& options, const std::vector<std::string>& methods) {
  if (options.find_first_not_of(" \t\n") == std::string::npos) return {};
  petsc_init();
  std::vector<std::string> list;
  for (const std::string& m : methods) {
    if (m == "auto") list.insert(list.end(), {"cholesky", "cg-gamg"});
    else list.push_back(m);
  }
  // Quietly: a refused value is reported here, not as PETSc's error stack.
  PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
  std::string error;
  // Each option alone first, so that a refused one is named.
  for (const std::string& one : split(options)) {
    for (const std::string& method : list) {
      PetscOptions opts = nullptr;
      if (PetscOptionsCreate(&opts) != 0) continue;
      if (PetscErrorCode rc = PetscOptionsInsertString(opts, one.c_str()))
        error = fmt::format("PETSc cannot read '{}': {}", one, reason(rc));
      else if (std::string why = configure(method, opts); !why.empty())
        error = fmt::format("PETSc refuses '{}' ({} solver): {}", one, method, why);
      PetscOptionsDestroy(&opts);
      if (!error.empty()) break;
    }
    if (!error.empty()) break;
  }
  // Then all of them together: the options no solver of `methods` reads.
  std::set<std::string> unused_in_all;
  bool first = true;
  for (const std::string& method : list) {
    if (!error.empty()) break;
    PetscOptions opts = nullptr;
    if (PetscOptionsCreate(&opts) != 0) continue;
    if (PetscOptionsInsertString(opts, options.c_str()) == 0 && configure(method, opts).empty()) {
      PetscInt n = 0;
      char** names = nullptr;
      char** values = nullptr;
      std::set<std::string> unused;
      if (PetscOptionsLeftGet(opts, &n, &names, &values) == 0) {
        for (PetscInt k = 0; k < n; ++k)
          if (!read_later(names[k])) unused.insert(std::string("-") + names[k]);
        PetscOptionsLeftRestore(opts, &n, &names, &values);
      }
      if (first) {
        unused_in_all = unused;
      } else {
        std::set<std::string> both;
        std::set_intersection(unused_in_all.begin(), unused_in_all.end(), unused.begin(),
                              unused.end(), std::inserter(both, both.begin()));
        unused_in_all = both;
      }
      first = false;
    }
    PetscOptionsDestroy(&opts);
  }
  PetscPopErrorHandler();
  if (!error.empty()) return error;
  if (!unused_in_all.empty()) {
    std::string names;
    for (const std::string& s : unused_in_all) names += (names.empty() ? "" : ", ") + s;
    return fmt::format("{} {} no option of the linear solver (misspelt?); the options it reads "
                       "are listed by -help",
                       names, unused_in_all.size() == 1 ? "is" : "are");
  }
  return {};
}

}  // namespace flexdem::quasi_static
