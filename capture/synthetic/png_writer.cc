#include "capture/synthetic/png_writer.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <queue>

#include "core/error.h"

namespace glint::synthetic {
namespace {

// ---- checksums -------------------------------------------------------------------------------------

const std::array<uint32_t, 256>& CrcTable() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  return table;
}

uint32_t Crc32(const uint8_t* data, size_t n, uint32_t crc = 0) {
  const auto& t = CrcTable();
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = t[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

uint32_t Adler32(const std::vector<uint8_t>& data) {
  constexpr uint32_t kMod = 65521;
  uint32_t a = 1, b = 0;
  size_t i = 0;
  while (i < data.size()) {
    const size_t end = std::min(data.size(), i + 5552);  // no overflow before the modulo
    for (; i < end; ++i) {
      a += data[i];
      b += a;
    }
    a %= kMod;
    b %= kMod;
  }
  return (b << 16) | a;
}

// ---- bit output (deflate packs bits from the least significant end) ---------------------------------

class BitWriter {
 public:
  explicit BitWriter(std::vector<uint8_t>* out) : out_(out) {}
  void Put(uint32_t bits, int count) {  // `count` <= 24 low bits of `bits`
    buffer_ |= static_cast<uint64_t>(bits) << filled_;
    filled_ += count;
    if (filled_ >= 32) {
      const uint32_t word = static_cast<uint32_t>(buffer_);
      const uint8_t bytes[4] = {static_cast<uint8_t>(word),
                                static_cast<uint8_t>(word >> 8),
                                static_cast<uint8_t>(word >> 16),
                                static_cast<uint8_t>(word >> 24)};
      out_->insert(out_->end(), bytes, bytes + 4);
      buffer_ >>= 32;
      filled_ -= 32;
    }
  }
  void Flush() {
    while (filled_ > 0) {
      out_->push_back(static_cast<uint8_t>(buffer_));
      buffer_ >>= 8;
      filled_ -= 8;
    }
    buffer_ = 0;
    filled_ = 0;
  }

 private:
  std::vector<uint8_t>* out_;
  uint64_t buffer_ = 0;
  int filled_ = 0;
};

// ---- Huffman codes ---------------------------------------------------------------------------------

// Code lengths (at most `limit` bits) for the frequencies; symbols of frequency 0 get length 0. The
// caller guarantees at least two symbols with non-zero frequency, so the code is complete.
std::vector<uint8_t> HuffmanLengths(std::vector<uint32_t> freq, int limit) {
  const int n = static_cast<int>(freq.size());
  std::vector<uint8_t> lengths(n, 0);
  for (;;) {
    // Huffman tree over the used symbols; ties broken by node index so that the result is deterministic.
    using Node = std::pair<uint64_t, int>;
    std::priority_queue<Node, std::vector<Node>, std::greater<Node>> heap;
    std::vector<int> parent;
    for (int s = 0; s < n; ++s)
      if (freq[s] > 0) {
        heap.push({freq[s], static_cast<int>(parent.size())});
        parent.push_back(-1);
      }
    const int leaves = static_cast<int>(parent.size());
    GLINT_CHECK(leaves >= 2);
    while (heap.size() > 1) {
      const Node a = heap.top();
      heap.pop();
      const Node b = heap.top();
      heap.pop();
      const int id = static_cast<int>(parent.size());
      parent.push_back(-1);
      parent[a.second] = id;
      parent[b.second] = id;
      heap.push({a.first + b.first, id});
    }
    int max_len = 0, leaf = 0;
    for (int s = 0; s < n; ++s) {
      if (freq[s] == 0) {
        lengths[s] = 0;
        continue;
      }
      int depth = 0;
      for (int v = leaf; parent[v] >= 0; v = parent[v]) ++depth;
      lengths[s] = static_cast<uint8_t>(std::min(depth, 255));
      max_len = std::max(max_len, depth);
      ++leaf;
    }
    if (max_len <= limit) return lengths;
    for (uint32_t& f : freq)  // flatten the distribution and try again
      if (f > 0) f = (f + 1) / 2;
  }
}

// Canonical codes for the lengths (RFC 1951, 3.2.2), bit-reversed for the LSB-first bit writer.
std::vector<uint32_t> CanonicalCodes(const std::vector<uint8_t>& lengths) {
  std::array<uint32_t, 17> count{}, next{};
  for (uint8_t l : lengths) ++count[l];
  count[0] = 0;
  uint32_t code = 0;
  for (int bits = 1; bits <= 16; ++bits) {
    code = (code + count[bits - 1]) << 1;
    next[bits] = code;
  }
  std::vector<uint32_t> codes(lengths.size(), 0);
  for (size_t s = 0; s < lengths.size(); ++s) {
    const int len = lengths[s];
    if (len == 0) continue;
    uint32_t c = next[len]++, reversed = 0;
    for (int i = 0; i < len; ++i) reversed |= ((c >> i) & 1u) << (len - 1 - i);
    codes[s] = reversed;
  }
  return codes;
}

// ---- deflate ---------------------------------------------------------------------------------------

constexpr int kMinRun = 6;  // shorter runs are cheaper as literals on noisy data

// Length symbol (257..285), its extra bits and their value, for a match length of 3..258.
void LengthSymbol(int length, int* symbol, int* extra_bits, int* extra) {
  static const int kBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
  static const int kExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  int k = 28;
  while (kBase[k] > length) --k;
  *symbol = 257 + k;
  *extra_bits = kExtra[k];
  *extra = length - kBase[k];
}

// True if data[i - 1] is repeated at least kMinRun times from i on (or, near the end, if data[i]
// repeats it). One 8-byte compare, so that the branch is predictable on noisy data.
inline bool RunAhead(const std::vector<uint8_t>& data, size_t i) {
  if (i + 7 > data.size()) return data[i] == data[i - 1];
  uint64_t word;
  std::memcpy(&word, data.data() + i - 1, 8);
  const uint64_t mask = (uint64_t{1} << (8 * (kMinRun + 1))) - 1;
  return ((word ^ (0x0101010101010101ull * data[i - 1])) & mask) == 0;
}

// One final dynamic-Huffman block: literals, and matches at distance 1 for runs of equal bytes.
void Deflate(const std::vector<uint8_t>& data, std::vector<uint8_t>* out) {
  // Tokens: a literal byte (< 256) or a run length (>= 3) stored as 256 + length.
  std::vector<uint16_t> tokens;
  tokens.reserve(data.size());
  out->reserve(out->size() + data.size() / 2);
  std::vector<uint32_t> lit_freq(286, 0);
  size_t i = 0;
  while (i < data.size()) {
    if (i > 0 && RunAhead(data, i)) {
      size_t run = 0;
      while (i + run < data.size() && run < 258 && data[i + run] == data[i - 1]) ++run;
      if (run >= kMinRun) {
        tokens.push_back(static_cast<uint16_t>(256 + run));
        int sym, eb, ev;
        LengthSymbol(static_cast<int>(run), &sym, &eb, &ev);
        ++lit_freq[sym];
        i += run;
        continue;
      }
    }
    tokens.push_back(data[i]);
    ++lit_freq[data[i]];
    ++i;
  }
  lit_freq[256] = 1;  // end of block
  if (std::count_if(lit_freq.begin(), lit_freq.end(), [](uint32_t f) { return f > 0; }) < 2) lit_freq[0] += 1;
  const std::vector<uint8_t> lit_len = HuffmanLengths(lit_freq, 15);
  const std::vector<uint32_t> lit_code = CanonicalCodes(lit_len);
  // Distances: only distance 1 (symbol 0) is used; two one-bit codes keep the code complete.
  const std::vector<uint8_t> dist_len = {1, 1};
  const std::vector<uint32_t> dist_code = CanonicalCodes(dist_len);

  int hlit = 286;
  while (hlit > 257 && lit_len[hlit - 1] == 0) --hlit;
  const int hdist = 2;
  // The code lengths, sent with the code-length alphabet (0..15 literally, no repeat codes).
  std::vector<uint8_t> all(lit_len.begin(), lit_len.begin() + hlit);
  all.insert(all.end(), dist_len.begin(), dist_len.end());
  std::vector<uint32_t> cl_freq(19, 0);
  for (uint8_t l : all) ++cl_freq[l];
  if (std::count_if(cl_freq.begin(), cl_freq.end(), [](uint32_t f) { return f > 0; }) < 2)
    ++cl_freq[all[0] == 0 ? 1 : 0];
  const std::vector<uint8_t> cl_len = HuffmanLengths(cl_freq, 7);
  const std::vector<uint32_t> cl_code = CanonicalCodes(cl_len);
  static const int kOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  int hclen = 19;
  while (hclen > 4 && cl_len[kOrder[hclen - 1]] == 0) --hclen;

  BitWriter bits(out);
  bits.Put(1, 1);  // BFINAL
  bits.Put(2, 2);  // BTYPE = 10: dynamic Huffman codes
  bits.Put(hlit - 257, 5);
  bits.Put(hdist - 1, 5);
  bits.Put(hclen - 4, 4);
  for (int k = 0; k < hclen; ++k) bits.Put(cl_len[kOrder[k]], 3);
  for (uint8_t l : all) bits.Put(cl_code[l], cl_len[l]);
  for (uint16_t t : tokens) {
    if (t < 256) {
      bits.Put(lit_code[t], lit_len[t]);
    } else {
      int sym, eb, ev;
      LengthSymbol(t - 256, &sym, &eb, &ev);
      bits.Put(lit_code[sym], lit_len[sym]);
      if (eb > 0) bits.Put(static_cast<uint32_t>(ev), eb);
      bits.Put(dist_code[0], dist_len[0]);  // distance 1: symbol 0, no extra bits
    }
  }
  bits.Put(lit_code[256], lit_len[256]);
  bits.Flush();
}

void PutBigEndian(std::vector<uint8_t>* out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<uint8_t>(v >> s));
}

void PutChunk(std::vector<uint8_t>* png, const char type[4], const std::vector<uint8_t>& data) {
  PutBigEndian(png, static_cast<uint32_t>(data.size()));
  const size_t start = png->size();
  png->insert(png->end(), type, type + 4);
  png->insert(png->end(), data.begin(), data.end());
  PutBigEndian(png, Crc32(png->data() + start, png->size() - start));
}

}  // namespace

std::vector<uint8_t> EncodePngGray8(const Image8& image) {
  GLINT_CHECK(image.width > 0 && image.height > 0);
  GLINT_CHECK(image.pixels.size() == static_cast<size_t>(image.width) * image.height);
  // Filtered scanlines: a filter-type byte (0, None) before every row.
  std::vector<uint8_t> raw;
  raw.reserve(static_cast<size_t>(image.width + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);
    const uint8_t* row = image.pixels.data() + static_cast<size_t>(y) * image.width;
    raw.insert(raw.end(), row, row + image.width);
  }
  std::vector<uint8_t> idat = {0x78, 0x01};  // zlib header: deflate, 32K window, no dictionary
  Deflate(raw, &idat);
  PutBigEndian(&idat, Adler32(raw));

  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  PutBigEndian(&ihdr, static_cast<uint32_t>(image.width));
  PutBigEndian(&ihdr, static_cast<uint32_t>(image.height));
  ihdr.insert(ihdr.end(), {8, 0, 0, 0, 0});  // 8 bits, grayscale, deflate, adaptive filtering, no interlace
  PutChunk(&png, "IHDR", ihdr);
  PutChunk(&png, "IDAT", idat);
  PutChunk(&png, "IEND", {});
  return png;
}

void WritePngGray8(const std::string& path, const Image8& image) {
  const std::vector<uint8_t> bytes = EncodePngGray8(image);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw Error(path + ": cannot open for writing");
  const size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
  const bool closed = std::fclose(f) == 0;
  if (written != bytes.size() || !closed) throw Error(path + ": write failed (disk full?)");
}

}  // namespace glint::synthetic
