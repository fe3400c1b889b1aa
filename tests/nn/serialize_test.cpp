// Model files: save -> load gives identical outputs and statistics; every malformed-file case
// gives an IoError naming the file.
#include "f1ope/nn/serialize.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::nn {
namespace {

namespace fs = std::filesystem;

MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

void write_bytes(const fs::path& p, const std::string& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

// Re-stamps the header's CRC after a deliberate payload/header edit (bytes 24..27).
void restamp_crc(std::string& b) {
  const std::uint32_t c = crc32(b.data() + 28, b.size() - 28);
  std::memcpy(&b[24], &c, 4);
}

TEST(Crc32, StandardCheckValue) {
  // The CRC-32/ISO-HDLC check value of "123456789".
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
}

TEST(Normalizer, FitNormalizeDenormalize) {
  MatrixXf X(2, 4);
  X << 1, 2, 3, 4,  //
      5, 5, 5, 5;
  const Normalizer n = Normalizer::fit(X, 1e-3f);
  EXPECT_FLOAT_EQ(n.mean(0), 2.5f);
  EXPECT_FLOAT_EQ(n.std(0), std::sqrt(1.25f));  // population std of 1..4
  EXPECT_FLOAT_EQ(n.std(1), 1e-3f);             // floored
  const MatrixXf Z = n.normalize(X);
  EXPECT_NEAR(Z(0, 0), (1 - 2.5) / std::sqrt(1.25), 1e-6);
  EXPECT_TRUE(n.denormalize(Z).isApprox(X, 1e-6f));
  EXPECT_THROW_MSG(n.normalize(MatrixXf(3, 1)), ShapeError, "[f1ope.nn.E040]");
}

TEST(Serialize, SaveLoadGivesIdenticalOutputs) {
  const fs::path dir = test::temp_dir("nn_serialize");
  const fs::path file = dir / "m.bin";
  const MlpShape s{9, {32, 16}, 14};
  const Mlp net(s, 77, InitScheme::kOrthogonal);
  const Normalizer in = Normalizer::fit(random_matrix(9, 50, 1)), out = Normalizer::fit(random_matrix(14, 50, 2));
  save_mlp(file, net, in, out);
  EXPECT_FALSE(fs::exists(temp_path_for(file)));
  Normalizer in2, out2;
  const Mlp loaded = load_mlp(file, &in2, &out2, &s);
  EXPECT_EQ(loaded.shape(), s);
  EXPECT_EQ(loaded.params(), net.params());
  EXPECT_EQ(in2.mean, in.mean);
  EXPECT_EQ(in2.std, in.std);
  EXPECT_EQ(out2.std, out.std);
  const MatrixXf X = random_matrix(9, 33, 3);
  MlpWorkspace w1, w2;
  const MatrixXf y1 = forward(net, X, w1);
  const MatrixXf y2 = forward(loaded, X, w2);
  EXPECT_EQ(y1, y2);  // bit-identical
}

TEST(Serialize, BundleRoundTrip) {
  ModelBundle b;
  b.kind = "dm-ll";
  b.set_attribute("dt", "0.05");
  b.set_attribute("members", "5");
  b.set_attribute("dt", "0.1");  // overwrite
  b.set_vector("empty", VectorXf());
  b.set_normalizer("state", Normalizer{VectorXf::Constant(7, 1.5f), VectorXf::Constant(7, 2.0f)});
  b.add_net("A0", Mlp(MlpShape{9, {8}, 98}, 1));
  b.add_net("B0", Mlp(MlpShape{9, {}, 28}, 2));  // no hidden layer
  const fs::path file = test::temp_dir("nn_bundle") / "sub" / "b.bin";  // parent created
  save_bundle(file, b);
  const ModelBundle r = load_bundle(file);
  EXPECT_EQ(r.kind, "dm-ll");
  EXPECT_EQ(r.attribute("dt"), "0.1");
  EXPECT_EQ(r.attributes.size(), 2u);
  EXPECT_EQ(r.vector("empty").size(), 0);
  EXPECT_EQ(r.normalizer("state").std, VectorXf::Constant(7, 2.0f));
  EXPECT_EQ(r.net("B0").params(), b.nets[1].second.params());
  EXPECT_EQ(r.net("A0").shape().to_string(), "9-8-98");
  EXPECT_THROW_MSG(r.attribute("nope", file.string()), IoError, "[f1ope.nn.E060] model file " + file.string());
  EXPECT_THROW_MSG(r.vector("nope"), IoError, "[f1ope.nn.E061]");
  EXPECT_THROW_MSG(r.net("C0"), IoError, "[f1ope.nn.E062] model file bundle: network 'C0' is missing");
  EXPECT_EQ(encode_bundle(r), encode_bundle(b));
}

class SerializeErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir("nn_serialize_err");
    good_ = dir_ / "good.bin";
    save_mlp(good_, Mlp(shape_, 5), Normalizer::identity(3), Normalizer::identity(2));
    bytes_ = read_file(good_);
    bad_ = dir_ / "bad.bin";
  }
  fs::path dir_, good_, bad_;
  MlpShape shape_{3, {4}, 2};
  std::string bytes_;
};

TEST_F(SerializeErrors, MissingFile) {
  EXPECT_THROW_MSG(load_bundle(dir_ / "absent.bin"), IoError, "[f1ope.nn.E051] model file ");
  EXPECT_THROW_MSG(load_bundle(dir_ / "absent.bin"), IoError, "absent.bin");
}

TEST_F(SerializeErrors, BadMagicAndTooShort) {
  std::string b = bytes_;
  b[0] = 'X';
  write_bytes(bad_, b);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E052] model file " + bad_.string() + ": not an f1ope model file");
  write_bytes(bad_, bytes_.substr(0, 10));
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E052]");
}

TEST_F(SerializeErrors, OtherVersion) {
  std::string b = bytes_;
  const std::uint32_t v = 2;
  std::memcpy(&b[8], &v, 4);
  write_bytes(bad_, b);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError,
                   "[f1ope.nn.E053] model file " + bad_.string() + ": format version 2, this build reads version 1");
}

TEST_F(SerializeErrors, TruncatedAndTrailing) {
  write_bytes(bad_, bytes_.substr(0, bytes_.size() - 5));
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E054] model file " + bad_.string() + ": truncated");
  write_bytes(bad_, bytes_ + "xyz");
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "trailing bytes");
}

TEST_F(SerializeErrors, CorruptPayloadFailsChecksum) {
  std::string b = bytes_;
  b[b.size() - 3] ^= 0x40;  // flip a bit inside a parameter
  write_bytes(bad_, b);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E055] model file " + bad_.string() + ": checksum mismatch");
}

TEST_F(SerializeErrors, StructurallyInconsistentPayload) {
  // Change the stored parameter count of the net and re-stamp the CRC: caught by the structure check.
  ModelBundle b = decode_bundle(bytes_, "x");
  std::string enc = encode_bundle(b);
  const std::uint64_t np = static_cast<std::uint64_t>(shape_.num_params());
  const std::size_t pos = enc.size() - np * 4 - 8;
  std::uint64_t stored;
  std::memcpy(&stored, &enc[pos], 8);
  ASSERT_EQ(stored, np);
  const std::uint64_t wrong = np + 1;
  std::memcpy(&enc[pos], &wrong, 8);
  restamp_crc(enc);
  write_bytes(bad_, enc);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E056] model file " + bad_.string() +
                                                   ": network 'net' of shape 3-4-2 stores 27 parameters, the shape needs 26");
  // A string length running past the end.
  std::string enc2 = encode_bundle(b);
  const std::uint32_t huge = 1u << 30;
  std::memcpy(&enc2[28], &huge, 4);  // kind length
  restamp_crc(enc2);
  write_bytes(bad_, enc2);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E057] model file " + bad_.string() + ": corrupt payload (kind");
}

TEST_F(SerializeErrors, ShapeAndKindMismatch) {
  const MlpShape other{3, {5}, 2};
  EXPECT_THROW_MSG(load_mlp(good_, nullptr, nullptr, &other), IoError,
                   "[f1ope.nn.E062] model file " + good_.string() + ": network 'net' has shape 3-4-2, expected 3-5-2");
  ModelBundle b = load_bundle(good_);
  b.kind = "adm";
  save_bundle(bad_, b);
  EXPECT_THROW_MSG(load_mlp(bad_), IoError, "[f1ope.nn.E059] model file " + bad_.string() + ": holds a 'adm' model");
  EXPECT_THROW_MSG(save_mlp(bad_, Mlp(shape_, 1), Normalizer::identity(4), Normalizer::identity(2)), ShapeError,
                   "[f1ope.nn.E043]");
}


// --- Hostile model files (issue 21) ---

/// A model file whose single network claims the given layer sizes but stores no parameters.
std::string file_claiming(std::uint32_t input, std::uint32_t hidden, std::uint32_t output) {
  std::string p;
  auto u32 = [&](std::uint32_t v) { p.append(reinterpret_cast<const char*>(&v), 4); };
  auto u64 = [&](std::uint64_t v) { p.append(reinterpret_cast<const char*>(&v), 8); };
  auto str = [&](const std::string& s) { u32(static_cast<std::uint32_t>(s.size())); p += s; };
  str("mlp");
  u32(0);  // attributes
  u32(0);  // vectors
  u32(1);  // networks
  str("net");
  u32(input);
  u32(1);
  u32(hidden);
  u32(output);
  const std::uint64_t np = std::uint64_t{input} * hidden + hidden + std::uint64_t{hidden} * output + output;
  u64(np);
  std::string h = "F1OPENN";
  h.push_back('\0');
  const std::uint32_t version = kModelFileVersion, flags = 0;
  h.append(reinterpret_cast<const char*>(&version), 4);
  h.append(reinterpret_cast<const char*>(&flags), 4);
  const std::uint64_t size = p.size();
  h.append(reinterpret_cast<const char*>(&size), 8);
  const std::uint32_t c = crc32(p.data(), p.size());
  h.append(reinterpret_cast<const char*>(&c), 4);
  return h + p;
}

TEST_F(SerializeErrors, BadInputFileClaiming1e10ParametersIsRefusedBeforeAllocating) {
  const std::string b = file_claiming(100000, 100000, 1);  // 1.00002e10 parameters in ~70 bytes
  ASSERT_LT(b.size(), 100u);
  write_bytes(bad_, b);
  EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E1422] model file " + bad_.string() +
                                                   ": network 'net' claims 10000200001 parameters but only 0 bytes follow");
  // Layer widths beyond the limit, and a 32-bit overflow of the old int count, are refused too.
  EXPECT_THROW_MSG(decode_bundle(file_claiming(3, 4000000000u, 2), "x"), IoError, "hidden size 4000000000 is outside");
  EXPECT_THROW_MSG(decode_bundle(file_claiming(0, 4, 2), "x"), IoError, "input size 0 is outside");
}

TEST_F(SerializeErrors, BadInputNonFiniteWeightsAreRefused) {
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    Mlp net(shape_, 5);
    net.mutable_params()(3) = bad;
    save_mlp(bad_, net, Normalizer::identity(3), Normalizer::identity(2));
    EXPECT_THROW_MSG(load_bundle(bad_), IoError, "[f1ope.nn.E1421] model file " + bad_.string() +
                                                     ": network parameters holds a non-finite value (entry 3 of 26)");
    ModelBundle b;
    b.kind = "x";
    b.set_vector("adam.v", VectorXf::Constant(4, bad));
    EXPECT_THROW_MSG(decode_bundle(encode_bundle(b), "v.bin"), IoError, "vector data holds a non-finite value");
  }
}

TEST_F(SerializeErrors, BadInputEmptyVectorsRoundTripAndDirectoriesAreRefused) {
  ModelBundle b;
  b.kind = "x";
  b.set_vector("empty", VectorXf());  // data() == nullptr: no memcpy(nullptr, _, 0)
  const ModelBundle r = decode_bundle(encode_bundle(b), "e.bin");
  EXPECT_EQ(r.vector("empty").size(), 0);
  EXPECT_THROW_MSG(load_bundle(dir_), IoError, "[f1ope.nn.E051]");
  EXPECT_THROW_MSG(load_bundle(dir_), IoError, "is a directory");
}

}  // namespace
}  // namespace f1ope::nn
