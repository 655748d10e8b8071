#include "odil/sim/mjcf_fragment.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "odil/robot/description.h"

namespace odil::sim {
namespace {

std::string Problem(const std::string& fragment) { return CheckMjcfFragment(fragment); }

TEST(MjcfFragment, EveryBuiltInFragmentPasses) {
  int checked = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::path(robot::AssetDir()) / "objects")) {
    if (entry.path().extension() != ".xml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(Problem(text.str()), "") << entry.path();
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(MjcfFragment, WholeElementsOfABodysKindsPass) {
  EXPECT_EQ(Problem("<!-- a comment with <tags> -->\n<geom type=\"box\" size=\"0.1 0.1 0.1\"/>"),
            "");
  EXPECT_EQ(Problem("<body name=\"${name}/lid\" pos=\"0 0 0.1\">\n"
                    "  <joint type=\"hinge\"/>\n  <geom size='0.02'/>\n  <site name=\"s\"/>\n"
                    "</body>\n<inertial mass=\"1\" pos=\"0 0 0\" diaginertia=\"1 1 1\"/>"),
            "");
  EXPECT_EQ(Problem("<geom name=\"a>b\" size=\"0.05\"/>"), "");  // '>' inside quotes.
}

TEST(MjcfFragment, AFragmentThatBreaksOutOfItsBodyIsRefused) {
  // Issue 23: accepted into the world, closing the object's body and opening another.
  const std::string evil =
      "<geom size=\"0.05\"/>\n</body><body name=\"evil\">\n<geom size=\"0.05\"/>";
  EXPECT_EQ(Problem(evil), "line 2: </body> closes an element the fragment did not open");
  EXPECT_EQ(Problem("<body>\n<geom size=\"0.05\"/>"), "line 1: <body> is never closed");
  EXPECT_EQ(Problem("<body>\n</geom>"), "line 2: </geom> closes <body> of line 1");
  EXPECT_NE(
      Problem("<worldbody><geom size=\"0.05\"/></worldbody>").find("<worldbody> is not allowed"),
      std::string::npos);
  EXPECT_NE(Problem("<?xml version=\"1.0\"?><geom size=\"0.05\"/>").find("not allowed"),
            std::string::npos);
  EXPECT_NE(Problem("geom size=0.05").find("text outside an element"), std::string::npos);
  EXPECT_NE(Problem("<geom size=\"0.05\"").find("never closed"), std::string::npos);
  EXPECT_NE(Problem("<geom size=\"0.05/>").find("attribute value never closed"), std::string::npos);
  EXPECT_NE(Problem("<!-- open").find("comment never closed"), std::string::npos);
}

TEST(MjcfFragment, GeomSizesOfATabletopObject) {
  // Issue 23: a 200 m box ran silently for two minutes.
  EXPECT_NE(Problem("<geom type=\"box\" size=\"200 0.1 0.1\"/>").find("geom size '200 0.1 0.1'"),
            std::string::npos);
  EXPECT_NE(Problem("<geom size=\"0\"/>").find("(0, 1] m"), std::string::npos);
  EXPECT_NE(Problem("<geom size=\"-0.1\"/>").find("(0, 1] m"), std::string::npos);
  EXPECT_NE(Problem("<geom size=\"abc\"/>").find("(0, 1] m"), std::string::npos);
  EXPECT_EQ(Problem("<geom size=\"1 0.5 0.001\"/>"), "");
  // fromto gives a capsule's or box's length without size: the same bound applies to it.
  EXPECT_NE(Problem("<geom type=\"box\" fromto=\"-100 0 0.05 100 0 0.05\" size=\"0.05 0.05\"/>")
                .find("the segment is 200 m long; at most 2 m"),
            std::string::npos);
  EXPECT_NE(Problem("<geom type=\"capsule\" fromto=\"0 0 0 0 0\" size=\"0.01\"/>")
                .find("expected six numbers"),
            std::string::npos);
  EXPECT_NE(Problem("<geom type=\"capsule\" fromto=\"0 0 0 nan 0 0\" size=\"0.01\"/>")
                .find("expected six numbers"),
            std::string::npos);
  EXPECT_EQ(Problem("<geom type=\"capsule\" fromto=\"0 0 0 0 0 0.3\" size=\"0.01\"/>"), "");
}

}  // namespace
}  // namespace odil::sim
