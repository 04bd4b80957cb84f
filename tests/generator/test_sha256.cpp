// SHA-256 against the FIPS 180-4 / NIST CSRC example vectors.
#include <gtest/gtest.h>

#include <string>

#include "pdma/generator/dataset.hpp"

namespace {

std::string sha(const std::string& s) {
  pdma::dataset::Sha256 h;
  h.update(s.data(), s.size());
  return h.hex_digest();
}

TEST(Sha256, NistVectors) {
  EXPECT_EQ(sha(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::string msg;
  for (int i = 0; i < 1000; ++i) msg.push_back(static_cast<char>(i * 7 + 3));
  pdma::dataset::Sha256 h;
  for (std::size_t i = 0; i < msg.size();) {
    const std::size_t step = 1 + (i * 13) % 97;
    const std::size_t n = std::min(step, msg.size() - i);
    h.update(msg.data() + i, n);
    i += n;
  }
  EXPECT_EQ(h.hex_digest(), sha(msg));
}

}  // namespace
