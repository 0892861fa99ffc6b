// The packing file of `flexdem generate` with specimen.source = "csv" (io/packing_csv.hpp): a
// header, comments and any of the separators are read; the unit and the shell apply; and a bad
// row, a bad radius or an empty file is an error naming the file and the line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.hpp"
#include "io/packing_csv.hpp"
#include "support/temp_dir.hpp"

namespace flexdem::io {
namespace {

class PackingCsv : public ::testing::Test {
 protected:
  void SetUp() override { std::filesystem::create_directories(dir); }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::string file(const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    return p;
  }
  std::string error_of(const std::string& path) {
    Particles p;
    try {
      read_packing_csv(path, 1e-6, 0, 1000, p);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  std::filesystem::path dir = test::temp_dir("packing_csv");
};

TEST_F(PackingCsv, reads_a_header_comments_separators_units_and_the_shell) {
  const std::string p = file("ok.csv",
                             "x_um,y_um,z_um,r_um\n# a comment\n0,0,0,15\n"
                             "32;0;0;15;20\n\n64\t0 0 14.5\n");
  Particles out;
  read_packing_csv(p, 1e-6, 6e-6, 3980, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out.id[0], 0);
  EXPECT_EQ(out.id[2], 2);
  EXPECT_DOUBLE_EQ(out.x[1], 32e-6);
  EXPECT_DOUBLE_EQ(out.radius[2], 14.5e-6);
  EXPECT_DOUBLE_EQ(out.contact_radius[0], 15e-6 + 6e-6);  // r + shell
  EXPECT_DOUBLE_EQ(out.contact_radius[1], 20e-6);         // given
}

TEST_F(PackingCsv, names_the_file_and_line_of_what_it_cannot_take) {
  EXPECT_EQ(error_of(file("bad.csv", "1,2,3,4\n1,2,x,4\n")),
            (dir / "bad.csv").string() +
                ":2: expected 4 or 5 numbers (x, y, z, r[, r_contact]), got '1 2 x 4'");
  // Only a first line that is not numbers is a header: three numbers are a short row.
  EXPECT_NE(error_of(file("three.csv", "1,2,3\n")).find("three.csv:1: expected"),
            std::string::npos);
  EXPECT_NE(error_of(file("short.csv", "0,0,0,1\n1,2,3\n")).find("short.csv:2: expected"),
            std::string::npos);
  EXPECT_NE(error_of(file("radius.csv", "0,0,0,10,5\n")).find("radius.csv:1: radius 1e-05 m and "
                                                               "contact radius 5e-06 m"),
            std::string::npos);
  EXPECT_EQ(error_of(file("empty.csv", "x,y,z,r\n")),
            "packing file '" + (dir / "empty.csv").string() + "' holds no particles");
  EXPECT_NE(error_of((dir / "missing.csv").string()).find("cannot read packing file"),
            std::string::npos);
}

}  // namespace
}  // namespace flexdem::io
