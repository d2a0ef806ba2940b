// OBJ reader: corner forms, negative indices, fan triangulation, normals, errors, the bunny.
#include "mend/io/obj.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace mend::obj {
namespace {

Mesh parseText(const std::string& text) { return parse(text.data(), text.size()); }

std::string parseError(const std::string& text) {
    try {
        parseText(text);
    } catch (const ParseError& error) {
        return error.what();
    }
    ADD_FAILURE() << "no ParseError for:\n" << text;
    return {};
}

TEST(ObjRead, CornerFormsNegativeIndicesAndFans) {
    const Mesh mesh = parseText(
        "# a comment\n"
        "mtllib none.mtl\n"
        "o square\n"
        "v 0 0 0\n"
        "v 1 0 0 1.0\n"
        "v 1 1 0 0.5 0.5 0.5\n"
        "v +0 1 -0\r\n"
        "vt 0 0\n"
        "vn 0 0 1\n"
        "s off\n"
        "f 1 2 3\n"
        "f 1/1 3/1 4/1\n"
        "f -4//1 -3//1 -2//1 -1//1\n"
        "f 1/1/1 2/1/1 3/1/1\n"
        "l 1 2\n");
    EXPECT_EQ(mesh.cloud.size(), 4u);
    EXPECT_EQ(mesh.cloud.positions(2, 1), 1.0f);
    EXPECT_EQ(mesh.cloud.positions(1, 0), 1.0f);
    EXPECT_EQ(mesh.triangleCount(), 1u + 1u + 2u + 1u);
    EXPECT_EQ(mesh.triangles, (std::vector<int32_t>{0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3, 0, 1, 2}));
    ASSERT_TRUE(mesh.cloud.hasNormals());  // every vertex is referenced with normal 1
    EXPECT_EQ(mesh.cloud.normals(3, 2), 1.0f);
}

TEST(ObjRead, NormalsByIndexWhenFacesNameNone) {
    const Mesh points = parseText("v 0 0 0\nv 1 0 0\nvn 0 0 2\nvn 0 1 0\n");
    ASSERT_TRUE(points.cloud.hasNormals());
    EXPECT_EQ(points.cloud.normals(0, 2), 2.0f);  // as written: no faces to average over
    EXPECT_TRUE(points.triangles.empty());
    // Averaged over the corners that reference them, then normalised.
    const Mesh averaged =
        parseText("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 0 0\nvn 0 1 0\nf 1//1 2//1 3//1\nf 1//2 3//2 2//2\n");
    ASSERT_TRUE(averaged.cloud.hasNormals());
    EXPECT_NEAR(averaged.cloud.normals(0, 0), std::sqrt(0.5f), 1e-6f);
    // Only some vertices have normals: none are reported.
    EXPECT_FALSE(parseText("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nvn 0 0 1\nf 1//1 2//1 3//1\n").cloud.hasNormals());
}

TEST(ObjErrors, MessagesGiveTheLine) {
    const std::string badNumber = parseError("v 0 0 0\nv 1 x 0\n");
    EXPECT_NE(badNumber.find("line 2"), std::string::npos) << badNumber;
    EXPECT_NE(badNumber.find("'x'"), std::string::npos) << badNumber;
    EXPECT_NE(parseError("v 0 0\n").find("missing z"), std::string::npos);
    const std::string range = parseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    EXPECT_NE(range.find("line 4"), std::string::npos) << range;
    EXPECT_NE(range.find("out of range"), std::string::npos) << range;
    EXPECT_NE(parseError("v 0 0 0\nf -2 1 1\n").find("out of range"), std::string::npos);
    EXPECT_NE(parseError("v 0 0 0\nv 0 0 0\nf 1 2\n").find("at least 3"), std::string::npos);
    EXPECT_NE(parseError("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 0 2\n").find("bad face index"), std::string::npos);
    EXPECT_NE(parseError("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1//5 2 3\n").find("normal index"), std::string::npos);
    EXPECT_NE(parseError("v 0 0 0\nv 0 0 0\nv 0 0 0\nf /1 2 3\n").find("no vertex index"), std::string::npos);
    EXPECT_THROW(read("/nonexistent_directory/x.obj"), InputError);
}

TEST(ObjRead, StanfordBunny) {
    const std::string path = "/usr/share/glmark2/models/bunny.obj";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not installed";
    const Mesh bunny = read(path);
    EXPECT_EQ(bunny.cloud.size(), 34835u);
    EXPECT_EQ(bunny.triangleCount(), 69666u);
    EXPECT_FALSE(bunny.cloud.hasNormals());
    EXPECT_TRUE(bunny.cloud.positions.allFinite());
    for (int32_t index : bunny.triangles) ASSERT_LT(static_cast<std::size_t>(index), bunny.cloud.size());
}

}  // namespace
}  // namespace mend::obj
