// The sweep file of `flexdem sweep` (app/sweep_file.hpp, docs/sweep.md): the cases are the
// cartesian product of the listed values, and a bad file gets a message naming the problem.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "app/sweep_file.hpp"
#include "core/errors.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

// A directory holding the base config a sweep file names (read_sweep checks that it exists).
fs::path make_dir(const std::string& name) {
  const fs::path d = flexdem::test::temp_dir("flexdem-sweep-file-test-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "base.toml") << "[specimen]\nsource = \"lattice\"\n";
  return d;
}

std::string write_sweep(const fs::path& d, const std::string& text) {
  std::ofstream(d / "sweep.toml") << text;
  return (d / "sweep.toml").string();
}

TEST(SweepFile, cases_are_the_cartesian_product_with_the_last_key_fastest) {
  const fs::path d = make_dir("product");
  const auto spec = flexdem::app::read_sweep(write_sweep(d, R"(
base = "base.toml"
[[param]]
key = "bond.kn"
values = [1e14, 5e14, 1e15]
[[param]]
key = "test.a"
values = ["0.3 mm", "auto"]
)"));
  ASSERT_EQ(spec.params.size(), 2u);
  EXPECT_EQ(spec.params[0].values[0], "1e14");  // short exponent form, not 100000000000000
  EXPECT_EQ(spec.params[1].values[0], "0.3 mm");
  const auto cases = flexdem::app::sweep_cases(spec);
  ASSERT_EQ(cases.size(), 6u);
  EXPECT_EQ(cases[0], (std::vector<std::size_t>{0, 0}));
  EXPECT_EQ(cases[1], (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(cases[5], (std::vector<std::size_t>{2, 1}));
}

TEST(SweepFile, bad_files_get_messages_naming_the_problem) {
  const fs::path d = make_dir("bad");
  auto message = [&](const std::string& text) {
    try {
      flexdem::app::read_sweep(write_sweep(d, text));
    } catch (const flexdem::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("[[param]]\nkey = \"bond.kn\"\nvalues = [1]\n").find("required key 'base'"),
            std::string::npos);
  EXPECT_NE(message("base = \"nope.toml\"\n[[param]]\nkey = \"bond.kn\"\nvalues = [1]\n")
                .find("no such file"),
            std::string::npos);
  EXPECT_NE(message("base = \"base.toml\"\n").find("no [[param]] table"), std::string::npos);
  EXPECT_NE(message("base = \"base.toml\"\nbsae = 1\n[[param]]\nkey = \"bond.kn\"\nvalues = [1]\n")
                .find("unknown key 'bsae'"),
            std::string::npos);
  EXPECT_NE(message("base = \"base.toml\"\n[[param]]\nkey = \"bond.kn\"\nvalues = []\n")
                .find("non-empty list"),
            std::string::npos);
  EXPECT_NE(message("base = \"base.toml\"\n[[param]]\nkey = \"bond.kn\"\nvalues = [1]\n"
                    "[[param]]\nkey = \"bond.kn\"\nvalues = [2]\n")
                .find("swept twice"),
            std::string::npos);
}

}  // namespace
