// PointCloud, Attribute and scalar-type basics.
#include "mend/point_cloud.h"
#include "mend/holes/coincident_points.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mend {
namespace {

TEST(PointCloudScalarTypes, SizesNamesAndAliases) {
    const std::pair<const char*, ScalarType> names[] = {
        {"char", ScalarType::Int8},      {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
        {"uint8", ScalarType::UInt8},    {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
        {"ushort", ScalarType::UInt16},  {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
        {"int32", ScalarType::Int32},    {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
        {"float", ScalarType::Float32},  {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
        {"float64", ScalarType::Float64}};
    for (const auto& [name, type] : names) {
        ASSERT_TRUE(parseScalarType(name).has_value()) << name;
        EXPECT_EQ(*parseScalarType(name), type) << name;
    }
    EXPECT_FALSE(parseScalarType("flaot").has_value());
    EXPECT_FALSE(parseScalarType("").has_value());
    EXPECT_EQ(scalarSize(ScalarType::Int8), 1u);
    EXPECT_EQ(scalarSize(ScalarType::UInt16), 2u);
    EXPECT_EQ(scalarSize(ScalarType::Float32), 4u);
    EXPECT_EQ(scalarSize(ScalarType::Float64), 8u);
    EXPECT_STREQ(scalarName(ScalarType::UInt8), "uchar");
    EXPECT_STREQ(scalarName(ScalarType::Float64), "double");
    for (const auto& [name, type] : names) EXPECT_EQ(*parseScalarType(scalarName(type)), type);
}

TEST(PointCloudAttribute, SetRoundsAndClampsIntegers) {
    Attribute colour("red", ScalarType::UInt8, 1, 4);
    colour.set(0, 0, 254.6);
    colour.set(1, 0, 300.0);
    colour.set(2, 0, -5.0);
    colour.set(3, 0, std::nan(""));
    EXPECT_EQ(colour.data<uint8_t>()[0], 255);
    EXPECT_EQ(colour.data<uint8_t>()[1], 255);
    EXPECT_EQ(colour.data<uint8_t>()[2], 0);
    EXPECT_EQ(colour.data<uint8_t>()[3], 0);

    Attribute label("label", ScalarType::Int16, 2, 2);
    label.set(1, 1, -40000.0);
    label.set(0, 1, -2.4);
    EXPECT_EQ(label.get(1, 1), -32768.0);
    EXPECT_EQ(label.get(0, 1), -2.0);
    EXPECT_EQ(label.points(), 2u);
    EXPECT_EQ(label.rowSize(), 4u);

    Attribute wide("u", ScalarType::UInt32, 1, 1);
    wide.set(0, 0, 1e12);
    EXPECT_EQ(wide.data<uint32_t>()[0], 4294967295u);
    Attribute precise("d", ScalarType::Float64, 1, 1);
    precise.set(0, 0, 0.1);
    EXPECT_EQ(precise.get(0), 0.1);
    Attribute single("f", ScalarType::Float32, 3, 1);
    single.set(0, 2, 0.1);
    EXPECT_EQ(single.get(0, 2), static_cast<double>(0.1f));
}

TEST(PointCloudAttributes, AddFindRemoveValidate) {
    PointCloud cloud;
    cloud.positions = RowMatrixX3f::Zero(5, 3);
    Attribute& probability = cloud.addAttribute("probability", ScalarType::Float32);
    EXPECT_EQ(probability.points(), 5u);
    EXPECT_EQ(&cloud.addAttribute("probability", ScalarType::Float32), cloud.find("probability"));
    EXPECT_THROW(cloud.addAttribute("probability", ScalarType::Int32), InputError);
    EXPECT_THROW(cloud.addAttribute("probability", ScalarType::Float32, 3), InputError);
    cloud.addAttribute("colour", ScalarType::UInt8, 3);
    EXPECT_NO_THROW(cloud.validate());
    EXPECT_EQ(cloud.find("colour")->bytes.size(), 15u);
    EXPECT_EQ(static_cast<const PointCloud&>(cloud).find("missing"), nullptr);

    cloud.find("colour")->bytes.pop_back();
    EXPECT_THROW(cloud.validate(), InputError);
    EXPECT_TRUE(cloud.removeAttribute("colour"));
    EXPECT_FALSE(cloud.removeAttribute("colour"));
    EXPECT_NO_THROW(cloud.validate());

    cloud.normals = RowMatrixX3f::Zero(4, 3);
    EXPECT_FALSE(cloud.hasNormals());
    EXPECT_THROW(cloud.validate(), InputError);
    cloud.normals = RowMatrixX3f::Zero(5, 3);
    EXPECT_TRUE(cloud.hasNormals());
    EXPECT_NO_THROW(cloud.validate());

    cloud.attributes.push_back(cloud.attributes.front());
    EXPECT_THROW(cloud.validate(), InputError);
}

}  // namespace
}  // namespace mend

namespace mend {
namespace {

TEST(CoincidentPoints, FirstRowPerPositionInInputOrder) {
    RowMatrixX3f positions(6, 3);
    positions << 1, 2, 3,  //
        0, 0, 0,           //
        1, 2, 3,           //
        -0.0f, 0, -0.0f,   // the same position as row 1: -0 is 0
        1, 2, 3.0000002f,  // one ulp away: its own position
        0, 0, 0;
    const CoincidentPoints coincident = findCoincidentPoints(positions);
    ASSERT_TRUE(coincident.any());
    EXPECT_EQ(coincident.firstRow, (std::vector<int32_t>{0, 1, 4}));
    EXPECT_EQ(coincident.distinctOf, (std::vector<int32_t>{0, 1, 0, 1, 2, 1}));

    PointCloud cloud;
    cloud.positions = positions;
    Attribute& label = cloud.addAttribute("label", ScalarType::Int16);
    for (int i = 0; i < 6; ++i) label.data<int16_t>()[i] = static_cast<int16_t>(10 * i);
    const PointCloud distinct = distinctRows(cloud, coincident);
    ASSERT_EQ(distinct.size(), 3u);
    EXPECT_EQ(distinct.positions.row(2), positions.row(4));
    EXPECT_EQ(distinct.find("label")->data<int16_t>()[1], 10);
    EXPECT_EQ(distinct.find("label")->data<int16_t>()[2], 40);
    distinct.validate();
}

TEST(CoincidentPoints, NoneInADistinctCloud) {
    RowMatrixX3f positions(3, 3);
    positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
    EXPECT_FALSE(findCoincidentPoints(positions).any());
}

}  // namespace
}  // namespace mend
