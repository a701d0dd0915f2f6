// libFuzzer target: the vocabulary file of the loop detector through kinect_vo::BinaryVocabulary::parse, what
// load() runs on the file's bytes. The first byte's bit 0 asks for the trailing checksum to be rewritten, so that
// damaged structure gets past the checksum to the checks behind it; the rest is the file. Invariants (abort on
// violation): a refused file gives a reason and leaves the vocabulary empty; an accepted one has words, reads its
// own serialisation back to the same bytes, and maps every descriptor (taken from the input) to a word it has, with
// an L1-normalised vector of finite positive values.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_input.h"
#include "kinect_vo/binary_vocabulary.h"

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}

std::uint64_t fnv1a(const std::string& bytes, std::size_t length) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < length; ++i) {
    h ^= static_cast<std::uint8_t>(bytes[i]);
    h *= 1099511628211ull;
  }
  return h;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kinect_vo::fuzz::FuzzInput in(data, size);
  const std::uint8_t flags = in.take<std::uint8_t>();
  std::string bytes = in.text(in.remaining());
  if ((flags & 1) && bytes.size() >= 8) {
    const std::uint64_t h = fnv1a(bytes, bytes.size() - 8);
    for (int i = 0; i < 8; ++i) bytes[bytes.size() - 8 + i] = static_cast<char>((h >> (8 * i)) & 0xff);
  }
  kinect_vo::BinaryVocabulary vocabulary;
  const std::string why = vocabulary.parse(bytes);
  if (!why.empty()) {
    require(vocabulary.empty() && vocabulary.wordCount() == 0);
    return 0;
  }
  require(vocabulary.wordCount() >= 1 && vocabulary.nodeCount() > vocabulary.wordCount());
  const std::string again = vocabulary.serialize();
  kinect_vo::BinaryVocabulary copy;
  require(copy.parse(again).empty());
  require(copy.serialize() == again);

  // Descriptors from the file's own bytes (centres and all): every one finds a word.
  const int rows = static_cast<int>(std::min<std::size_t>(64, bytes.size() / kinect_vo::kVocabularyDescriptorBytes));
  if (rows == 0) return 0;
  cv::Mat descriptors(rows, kinect_vo::kVocabularyDescriptorBytes, CV_8UC1, const_cast<char*>(bytes.data()));
  std::vector<std::uint32_t> words;
  const kinect_vo::BowVector bow = vocabulary.transform(descriptors, &words);
  require(words.size() == static_cast<std::size_t>(rows));
  for (std::uint32_t w : words) require(w < vocabulary.wordCount());
  double sum = 0.0;
  for (std::size_t i = 0; i < bow.entries.size(); ++i) {
    require(std::isfinite(bow.entries[i].second) && bow.entries[i].second > 0.0f);
    require(bow.entries[i].first < vocabulary.wordCount());
    require(i == 0 || bow.entries[i].first > bow.entries[i - 1].first);
    sum += bow.entries[i].second;
  }
  require(bow.entries.empty() || std::abs(sum - 1.0) < 1e-3);
  const double self = kinect_vo::BinaryVocabulary::score(bow, bow);
  require(bow.entries.empty() ? self == 0.0 : std::abs(self - 1.0) < 1e-3);
  return 0;
}
