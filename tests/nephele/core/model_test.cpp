#include "nephele/core/model.h"

#include "nephele/util/base64.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <sstream>

#include <gtest/gtest.h>

namespace nephele {
namespace {

CloudModel sampleModel() {
    CloudModel m;
    m.width = 720;
    m.height = 480;
    m.pixelSizeKm = 8.0;
    m.baseHeight = 1.5f;
    m.verticalScale = 0.2f;
    m.synthesis.kappa1 = 0.9f;
    m.synthesis.gain = 1.1f;
    m.synthesis.backgroundValue = 0.27f;
    m.source = {"irma.png", "paper", 0.5f};
    m.metaballs = {{{412.5f, 300.5f, 3.2f}, 12.0f, 0.031f}, {{1.5f, 2.5f, 0.0f}, 1.0f, 0.123456789f}};
    return m;
}

TEST(Model, RoundTripIsExact) {
    test::TempDir dir;
    CloudModel m = sampleModel();
    writeModel(dir.file("m.json"), m);
    CloudModel r = readModel(dir.file("m.json"));
    EXPECT_EQ(r.width, m.width);
    EXPECT_EQ(r.height, m.height);
    EXPECT_EQ(r.pixelSizeKm, m.pixelSizeKm);
    EXPECT_EQ(r.baseHeight, m.baseHeight);
    EXPECT_EQ(r.verticalScale, m.verticalScale);
    EXPECT_EQ(r.synthesis.kappa1, m.synthesis.kappa1);
    EXPECT_EQ(r.synthesis.gain, m.synthesis.gain);
    EXPECT_EQ(r.synthesis.backgroundValue, m.synthesis.backgroundValue);
    EXPECT_EQ(r.source.method, "paper");
    ASSERT_EQ(r.metaballs.size(), m.metaballs.size());
    for (size_t i = 0; i < m.metaballs.size(); ++i) {
        EXPECT_EQ(r.metaballs[i].center, m.metaballs[i].center);
        EXPECT_EQ(r.metaballs[i].radius, m.metaballs[i].radius);
        EXPECT_EQ(r.metaballs[i].density, m.metaballs[i].density);
    }
}

TEST(Model, BackgroundImageReference) {
    CloudModel m = sampleModel();
    m.synthesis.backgroundValue.reset();
    m.synthesis.backgroundImage = "m.background.png";
    std::stringstream ss;
    writeModel(ss, m);
    EXPECT_NE(ss.str().find("\"image\": \"m.background.png\""), std::string::npos);
    CloudModel r = readModel(ss, "m.json");
    EXPECT_FALSE(r.synthesis.backgroundValue.has_value());
    EXPECT_EQ(r.synthesis.backgroundImage, "m.background.png");
}

// Every malformed model gives an Error whose message names the file and the problem.
void expectBad(const std::string& text, const std::string& what) {
    std::istringstream in(text);
    try {
        readModel(in, "bad.json");
        FAIL() << "accepted: " << text;
    } catch (const Error& e) {
        std::string msg = e.what();
        EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
        EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
}

std::string withBall(const std::string& ball) {
    return R"({"format":"nephele.clouds","version":1,"width":4,"height":4,"pixel_size_km":1,"base_height":0,
      "vertical_scale":1,"synthesis":{"kappa1":1,"gain":1,"background":{"value":0.1}},"metaballs":[)" +
           ball + "]}";
}

TEST(Model, RejectsMalformedFiles) {
    expectBad("", "not valid JSON");
    expectBad("{\"format\": ", "not valid JSON");
    expectBad("[1,2]", "not a nephele model");
    expectBad(R"({"format":"other","version":1})", "not a nephele model");
    expectBad(R"({"format":"nephele.clouds","version":7})", "version 7");
    expectBad(R"({"format":"nephele.clouds","version":1,"width":4})", "height");
    expectBad(withBall(R"({"center":[1,2,3],"radius":-1,"density":0.1})"), "metaballs[0].radius");
    expectBad(withBall(R"({"center":[1,2,3],"radius":1,"density":-0.1})"), "density");
    expectBad(withBall(R"({"center":[1,2],"radius":1,"density":0.1})"), "center");
    expectBad(withBall(R"({"center":[1,2,3],"radius":"big","density":0.1})"), "must be a number");
    expectBad(withBall(R"({"center":[1,2,3],"radius":NaN,"density":0.1})"), "not valid JSON");
    EXPECT_NO_THROW({
        std::istringstream in(withBall(R"({"center":[1,2,3],"radius":1,"density":0.1})"));
        readModel(in, "ok.json");
    });
}

// Version 3: metaball ids (coherent fits) round-trip; a model without ids stays version 1 or 2;
// ids are refused in older versions, out of range, or twice.
TEST(Model, MetaballIdsRoundTripInVersion3) {
    CloudModel m;
    m.width = 5;
    m.height = 3;
    m.synthesis.backgroundValue = 0.2f;
    m.metaballs = {{{2, 1, 1}, 2, 0.1f}, {{3, 1, 1}, 1, 0.2f}};
    EXPECT_EQ(modelVersion(m), 1);
    m.metaballs[0].id = 7;
    m.metaballs[1].id = 4000000000u;
    EXPECT_EQ(modelVersion(m), 3);
    std::stringstream ss;
    writeModel(ss, m);
    EXPECT_NE(ss.str().find("\"version\": 3"), std::string::npos) << ss.str();
    CloudModel back = readModel(ss, "m.json");
    ASSERT_EQ(back.metaballs.size(), 2u);
    EXPECT_EQ(back.metaballs[0].id, 7u);
    EXPECT_EQ(back.metaballs[1].id, 4000000000u);
    auto v3 = [](const std::string& balls) {
        std::string s = withBall(balls);
        s.replace(s.find("\"version\":1"), 11, "\"version\":3");
        return s;
    };
    expectBad(withBall(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":3})"), "needs model version 3");
    expectBad(v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":0})"), "metaballs[0].id");
    expectBad(v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":-2})"), "metaballs[0].id");
    expectBad(v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":1.5})"), "metaballs[0].id");
    expectBad(v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":4294967296})"), "metaballs[0].id");
    expectBad(
        v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":5},{"center":[1,2,3],"radius":1,"density":0.1,"id":5})"),
        "must be unique");
    std::istringstream ok(
        v3(R"({"center":[1,2,3],"radius":1,"density":0.1,"id":5},{"center":[1,2,3],"radius":1,"density":0.1})"));
    EXPECT_EQ(readModel(ok, "ok.json").metaballs[1].id, 0u);
}

TEST(Base64, Rfc4648VectorsAndRejects) {
    auto enc = [](std::string_view s) {
        return base64Encode(std::span(reinterpret_cast<const uint8_t*>(s.data()), s.size()));
    };
    EXPECT_EQ(enc(""), "");
    EXPECT_EQ(enc("f"), "Zg==");
    EXPECT_EQ(enc("fo"), "Zm8=");
    EXPECT_EQ(enc("foo"), "Zm9v");
    EXPECT_EQ(enc("foob"), "Zm9vYg==");
    EXPECT_EQ(enc("fooba"), "Zm9vYmE=");
    EXPECT_EQ(enc("foobar"), "Zm9vYmFy");
    for (std::string_view s : {"", "f", "fo", "foo", "foob", "fooba", "foobar"}) {
        auto back = base64Decode(enc(s));
        ASSERT_TRUE(back);
        EXPECT_EQ(std::string(back->begin(), back->end()), s);
    }
    EXPECT_FALSE(base64Decode("Zm9"));   // length
    EXPECT_FALSE(base64Decode("Zm=v"));  // padding inside
    EXPECT_FALSE(base64Decode("Zm9v!A=="));
    EXPECT_FALSE(base64Decode("Z==="));
}

// Version 2: the detail field round-trips exactly (on the file's steps); version 1 still reads.
TEST(Model, DetailFieldRoundTripsInVersion2) {
    CloudModel m;
    m.width = 5;
    m.height = 3;
    m.synthesis.backgroundValue = 0.2f;
    m.metaballs = {{{2, 1, 1}, 2, 0.1f}};
    EXPECT_EQ(modelVersion(m), 1);
    for (int i = 0; i < 15; ++i) m.detail.factor.push_back(quantiseDetail(0.37f * float(i)));
    EXPECT_EQ(modelVersion(m), 2);
    std::stringstream ss;
    writeModel(ss, m);
    CloudModel back = readModel(ss, "m.json");
    EXPECT_EQ(back.detail.factor, m.detail.factor);
    // Bilinear between pixel centres, clamped at the edges.
    EXPECT_FLOAT_EQ(detailAt(back, 0.5f, 0.5f), m.detail.factor[0]);
    EXPECT_FLOAT_EQ(detailAt(back, 1.0f, 0.5f), 0.5f * (m.detail.factor[0] + m.detail.factor[1]));
    EXPECT_FLOAT_EQ(detailAt(back, 0.2f, 2.9f), m.detail.factor[10]);  // clamped in the edge pixels
    EXPECT_EQ(detailAt(back, -3.0f, 1.0f), 1.0f);                      // beyond the image
    EXPECT_EQ(detailAt(back, 1.0f, 3.5f), 1.0f);
    back.detail = {};
    EXPECT_EQ(detailAt(back, 1.0f, 1.0f), 1.0f);
}

TEST(Model, RejectsBadDetailFields) {
    auto v2 = [](const std::string& detail, int version = 2) {
        return R"({"format":"nephele.clouds","version":)" + std::to_string(version) +
               R"(,"width":2,"height":1,"pixel_size_km":1,"base_height":0,"vertical_scale":1,
                  "synthesis":{"kappa1":1,"gain":1,"background":{"value":0.1}},"metaballs":[],"detail":)" +
               detail + "}";
    };
    const std::string ok = R"({"type":"column_factor","encoding":"uint16le-base64","step":0.001,"data":"AQACAA=="})";
    EXPECT_NO_THROW({
        std::istringstream in(v2(ok));
        CloudModel m = readModel(in, "ok.json");
        EXPECT_FLOAT_EQ(m.detail.factor[1], 0.002f);
    });
    expectBad(v2(ok, 1), "needs model version 2");
    expectBad(v2(ok, 4), "version 4");  // versions 1 to 3 are read
    EXPECT_NO_THROW({
        std::istringstream in(v2(ok, 3));  // version 3 (ids) may carry detail too
        readModel(in, "ok3.json");
    });
    expectBad(v2(R"({"type":"noise","encoding":"uint16le-base64","step":0.001,"data":"AQACAA=="})"), "detail.type");
    expectBad(v2(R"({"type":"column_factor","encoding":"f32","step":0.001,"data":"AQACAA=="})"), "detail.encoding");
    expectBad(v2(R"({"type":"column_factor","encoding":"uint16le-base64","step":-1,"data":"AQACAA=="})"),
              "detail.step");
    expectBad(v2(R"({"type":"column_factor","encoding":"uint16le-base64","step":0.001,"data":"AQAC"})"), "needs 8");
    expectBad(v2(R"({"type":"column_factor","encoding":"uint16le-base64","step":0.001,"data":"AQ!CAA=="})"),
              "not valid base64");
    expectBad(v2(R"({"type":"column_factor","encoding":"uint16le-base64","step":0.001,"data":7})"), "base64 string");
    expectBad(v2(R"({"type":"column_factor","encoding":"uint16le-base64","step":0.001})"), "detail.data");
}

TEST(Model, DetailNoiseRoundTripsInVersion2) {
    CloudModel m;
    m.width = 5;
    m.height = 3;
    m.pixelSizeKm = 4;
    m.synthesis.backgroundValue = 0.2f;
    EXPECT_EQ(modelVersion(m), 1);
    m.noise = {0.7f, 1.5f, 4000000000U};
    EXPECT_EQ(modelVersion(m), 2);  // the noise alone makes a version 2 file
    std::stringstream ss;
    writeModel(ss, m);
    CloudModel back = readModel(ss, "m.json");
    EXPECT_EQ(back.noise.amount, 0.7f);
    EXPECT_EQ(back.noise.scaleKm, 1.5f);
    EXPECT_EQ(back.noise.seed, 4000000000U);
    EXPECT_TRUE(back.detail.empty());
    EXPECT_FLOAT_EQ(noiseScaleKm(back.noise, back.pixelSizeKm), 1.5f);
    EXPECT_FLOAT_EQ(noiseScaleKm(DetailNoise{0.5f, 0, 1}, 4.0), 2.0f);  // 0: half a pixel

    auto with = [](const std::string& noise, int version = 2) {
        return R"({"format":"nephele.clouds","version":)" + std::to_string(version) +
               R"(,"width":2,"height":1,"pixel_size_km":1,"base_height":0,"vertical_scale":1,
                  "synthesis":{"kappa1":1,"gain":1,"background":{"value":0.1}},"metaballs":[],"detail_noise":)" +
               noise + "}";
    };
    expectBad(with(R"({"amount":0.5,"scale_km":1,"seed":1})", 1), "'detail_noise' needs model version 2");
    expectBad(with(R"({"amount":1.5,"scale_km":1,"seed":1})"), "'detail_noise.amount' is 1.5");
    expectBad(with(R"({"amount":0.5,"scale_km":-1,"seed":1})"), "'detail_noise.scale_km'");
    expectBad(with(R"({"amount":0.5,"scale_km":1,"seed":-3})"), "'detail_noise.seed' is -3");
    expectBad(with(R"({"amount":0.5,"scale_km":1,"seed":1.5})"), "'detail_noise.seed'");
    expectBad(with(R"({"amount":0.5,"scale_km":1})"), "detail_noise.seed");
    expectBad(with(R"({"amount":"a","scale_km":1,"seed":1})"), "'detail_noise.amount' must be a number");
}

TEST(Model, MissingFileNamed) {
    try {
        readModel("/nonexistent/model.json");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/model.json"), std::string::npos);
    }
}

}  // namespace
}  // namespace nephele
