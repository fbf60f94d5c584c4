#include "uavkf/io/ulog.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <unordered_map>

namespace uavkf::io {
namespace {

namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little, "ULog data is read in place");

constexpr std::array<std::uint8_t, 7> kMagic{0x55, 0x4C, 0x6F, 0x67, 0x01, 0x12, 0x35};
constexpr std::array<std::uint8_t, 8> kSyncMagic{0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12};
constexpr std::size_t kFileHeaderSize = 16;
constexpr std::size_t kMessageHeaderSize = 3;
constexpr std::size_t kFlagBitsSize = 40;              // 8 + 8 flag bytes, 3 uint64 offsets
constexpr std::size_t kMaxBodySize = 65535;            // the uint16 size field
constexpr std::size_t kMaxRowSize = kMaxBodySize - 2;  // a data message's body: msg_id, row
constexpr std::size_t kMaxNesting = 32;
// Limits against hostile files, each checked before the memory it guards is allocated:
// a format, field or type name: PX4's longest are under 64 bytes (and the key of an I/P
// message is at most 255 by its uint8 length)
constexpr std::size_t kMaxNameLength = 255;
// a flattened column name ("esc[7].esc_rpm"), nesting joins names: PX4's are under 100 bytes
constexpr std::size_t kMaxColumnNameLength = 512;
// scalars of one format laid out (a subscription's columns): PX4's widest topics have a few
// hundred; each column costs ~48 bytes plus its name, so a 20-byte "uint8_t[65000] x;" would
// otherwise make 3 MB of columns per subscription
constexpr std::size_t kMaxColumns = 4096;
// subscriptions (A messages) in a file: PX4's logger writes a few hundred at most
constexpr std::size_t kMaxSubscriptions = 1024;
// The reader's memory for a file (formats, laid-out columns, per-subscription copies, rows,
// values, texts) is charged before it is allocated and may not exceed
// kMemoryPerFileByte × the file's size + kMemoryAllowance: the real logs need at most 4.6
// bytes a byte, 1–1.3 whole (rows are kept without the trailing padding a writer may leave
// out, so they never outgrow the file); the allowance holds one format of kMaxColumns
// columns with the longest names and a subscription's copy of it.
constexpr std::size_t kMemoryPerFileByte = 8;
constexpr std::size_t kMemoryAllowance = std::size_t{8} << 20;  // 8 MiB
constexpr std::int32_t kNoSubscription = -1;
constexpr std::int32_t kUnsubscribed = -2;

using Body = std::span<const std::uint8_t>;
using Stack = std::vector<std::string_view>;  // the formats being laid out, outermost first

struct BasicType {
  std::string_view name;
  UlogType type;
  std::size_t size;
};

constexpr std::array<BasicType, 12> kBasicTypes{{{"int8_t", UlogType::Int8, 1},
                                                 {"uint8_t", UlogType::UInt8, 1},
                                                 {"int16_t", UlogType::Int16, 2},
                                                 {"uint16_t", UlogType::UInt16, 2},
                                                 {"int32_t", UlogType::Int32, 4},
                                                 {"uint32_t", UlogType::UInt32, 4},
                                                 {"int64_t", UlogType::Int64, 8},
                                                 {"uint64_t", UlogType::UInt64, 8},
                                                 {"float", UlogType::Float, 4},
                                                 {"double", UlogType::Double, 8},
                                                 {"bool", UlogType::Bool, 1},
                                                 {"char", UlogType::Char, 1}}};

const BasicType* basic_type(std::string_view name) {
  for (const BasicType& t : kBasicTypes)
    if (t.name == name) return &t;
  return nullptr;
}

std::size_t size_of(UlogType type) { return kBasicTypes[static_cast<std::size_t>(type)].size; }

template <class T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

double decode(UlogType type, const std::uint8_t* p) {
  switch (type) {
    case UlogType::Int8:
      return load<std::int8_t>(p);
    case UlogType::UInt8:
      return load<std::uint8_t>(p);
    case UlogType::Int16:
      return load<std::int16_t>(p);
    case UlogType::UInt16:
      return load<std::uint16_t>(p);
    case UlogType::Int32:
      return load<std::int32_t>(p);
    case UlogType::UInt32:
      return load<std::uint32_t>(p);
    case UlogType::Int64:
      return static_cast<double>(load<std::int64_t>(p));
    case UlogType::UInt64:
      return static_cast<double>(load<std::uint64_t>(p));
    case UlogType::Float:
      return load<float>(p);
    case UlogType::Double:
      return load<double>(p);
    case UlogType::Bool:
      return load<std::uint8_t>(p) != 0;  // a byte other than 0/1 is no bool
    case UlogType::Char:
      return static_cast<char>(load<std::uint8_t>(p));
  }
  return 0.0;
}

std::string_view text(Body b) { return {reinterpret_cast<const char*>(b.data()), b.size()}; }

// A name from the file, safe to put into an error message.
std::string printable(std::string_view s) {
  std::string out(s.substr(0, 64));
  for (char& c : out)
    if (c < 0x20 || c > 0x7e) c = '?';
  return s.size() > 64 ? out + "..." : out;
}

std::string hex(unsigned byte) {
  constexpr char kDigits[] = "0123456789abcdef";
  return std::string("0x") + kDigits[(byte >> 4) & 0xf] + kDigits[byte & 0xf];
}

// "type name" or "type[n] name"; nullopt if malformed.
std::optional<UlogField> parse_field(std::string_view s) {
  const std::size_t space = s.find(' ');
  if (space == std::string_view::npos || space == 0 || space + 1 == s.size()) return std::nullopt;
  std::string_view type = s.substr(0, space);
  const std::string_view name = s.substr(space + 1);
  if (name.find(' ') != std::string_view::npos) return std::nullopt;
  UlogField f;
  if (const std::size_t open = type.find('['); open != std::string_view::npos) {
    const std::string_view digits = type.substr(open + 1, type.size() - open - 2);
    std::size_t n = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (open == 0 || type.back() != ']' || digits.empty() || ec != std::errc{} ||
        end != digits.data() + digits.size() || n > kMaxBodySize)
      return std::nullopt;
    f.array_length = n;
    type = type.substr(0, open);
  }
  f.type = type;
  f.name = name;
  return f;
}

// A format's size and columns, offsets from its start.
struct Layout {
  std::size_t size = 0;
  std::vector<UlogColumn> columns;
  std::size_t longest_name = 0;  // of its columns
  std::size_t bytes = 0;         // the memory of `columns`, charged per copy
};

// The heap bytes of a std::string of `length` characters (libstdc++ keeps 15 in place).
std::size_t heap(std::size_t length) { return length > 15 ? length + 1 : 0; }

std::size_t digits(std::size_t n) { return std::to_string(n).size(); }

// The approximate memory of one map entry or list element beside its own payload.
constexpr std::size_t kEntryBytes = 64;

class Parser {
 public:
  Parser(Body bytes, const std::string& name, const UlogOptions& options)
      : file_(name),
        b_(bytes),
        options_(options),
        limit_(kMemoryPerFileByte * bytes.size() + kMemoryAllowance) {}

  UlogFile run() {
    if (b_.size() < kFileHeaderSize)
      fail("file of " + std::to_string(b_.size()) + " bytes, shorter than the 16-byte header");
    if (!std::equal(kMagic.begin(), kMagic.end(), b_.begin())) fail("not a ULog file (wrong magic bytes)");
    out_.version = b_[7];  // any version is read: the spec asks parsers to try newer ones
    out_.start_us = load<std::uint64_t>(&b_[8]);
    pos_ = kFileHeaderSize;
    if (b_.size() - pos_ >= kMessageHeaderSize && b_[pos_ + 2] == 'B') {
      const std::size_t size = load<std::uint16_t>(&b_[pos_]);
      if (b_.size() - pos_ - kMessageHeaderSize >= size) {
        at_ = pos_;
        pos_ += kMessageHeaderSize + size;
        flag_bits(b_.subspan(at_ + kMessageHeaderSize, size));
      }
    }
    // Appended data is read as part of the Data section; a message the first writer left
    // unfinished at an offset is dropped (pyulog does the same).
    for (const std::uint64_t offset : out_.appended_offsets)
      messages(static_cast<std::size_t>(offset), false);
    messages(b_.size(), true);
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw FormatError(file_ + ": offset " + std::to_string(at_) + ": " + why);
  }

  // Counts `bytes` against the file's memory budget, before they are allocated.
  void charge(std::size_t bytes) {
    if (bytes > limit_ - used_)
      fail("reading this file would take more than " + std::to_string(limit_) + " bytes of memory (" +
           std::to_string(kMemoryPerFileByte) + " per byte of its " + std::to_string(b_.size()) +
           " bytes + " + std::to_string(kMemoryAllowance >> 20) +
           " MiB): its formats or subscriptions amplify it");
    used_ += bytes;
  }

  void need(Body b, std::size_t n, const char* what) const {
    if (b.size() < n)
      fail(std::string(what) + " message of " + std::to_string(b.size()) + " bytes, needs " +
           std::to_string(n));
  }

  // The messages from pos_ up to `end`; `last`: `end` is the end of the file.
  void messages(std::size_t end, bool last) {
    while (pos_ < end) {
      at_ = pos_;
      const std::size_t left = end - pos_;
      const std::size_t size = left >= kMessageHeaderSize ? load<std::uint16_t>(&b_[pos_]) : 0;
      if (left < kMessageHeaderSize || left - kMessageHeaderSize < size) {
        if (last && options_.reject_truncated)
          fail(left < kMessageHeaderSize
                   ? "message header runs past the end of the file"
                   : "message of " + std::to_string(size) + " bytes runs past the end of the file (" +
                         std::to_string(b_.size()) + " bytes)");
        if (last) out_.truncated_at = pos_;
        pos_ = end;
        return;
      }
      const std::uint8_t type = b_[pos_ + 2];
      const Body body = b_.subspan(pos_ + kMessageHeaderSize, size);
      pos_ += kMessageHeaderSize + size;
      message(type, body);
    }
  }

  void message(std::uint8_t type, Body b) {
    switch (type) {
      case 'F':
        format(b);
        break;
      case 'I': {
        auto [key, value] = key_value(b);
        out_.info.insert_or_assign(std::move(key), std::move(value));
        break;
      }
      case 'M':
        info_multi(b);
        break;
      case 'P':
        parameter(b);
        break;
      case 'Q':
        default_parameter(b);
        break;
      case 'A':
        in_data_ = true;
        subscribe(b);
        break;
      case 'R':
        unsubscribe(b);
        break;
      case 'D':
        data(b);
        break;
      case 'L':
      case 'C':
        in_data_ = true;
        logged(type == 'C', b);
        break;
      case 'S':
        need(b, kSyncMagic.size(), "sync");
        if (!std::equal(kSyncMagic.begin(), kSyncMagic.end(), b.begin()))
          fail("sync message without the sync magic");
        break;
      case 'O':
        need(b, 2, "dropout");
        charge(sizeof(UlogDropout));
        out_.dropouts.push_back({last_t_us_, load<std::uint16_t>(b.data())});
        break;
      case 'B':
        fail("a flag bits message must be the first message");
      default:
        if (!options_.skip_unknown_types)
          fail("unknown message type " + hex(type) +
               (type >= 0x20 && type < 0x7f ? std::string(" '") + char(type) + "'" : ""));
    }
  }

  void flag_bits(Body b) {
    need(b, kFlagBitsSize, "flag bits");  // longer: fields of a later version, ignored
    std::copy_n(b.begin(), 8, out_.compat_flags.begin());
    std::copy_n(b.begin() + 8, 8, out_.incompat_flags.begin());
    const auto& incompat = out_.incompat_flags;
    if ((incompat[0] & ~1u) != 0 ||
        std::any_of(incompat.begin() + 1, incompat.end(), [](std::uint8_t x) { return x != 0; }))
      fail("unknown incompatible flag bits set: the spec forbids reading this log");
    if ((incompat[0] & 1u) == 0) return;
    std::size_t previous = pos_;
    for (std::size_t i = 0; i < 3; ++i) {
      const std::uint64_t offset = load<std::uint64_t>(&b[16 + 8 * i]);
      if (offset == 0) continue;
      if (offset < previous || offset > b_.size() || (i > 0 && out_.appended_offsets.size() != i))
        fail("appended data offset " + std::to_string(offset) + " out of order or outside the file (" +
             std::to_string(b_.size()) + " bytes)");
      out_.appended_offsets.push_back(offset);
      previous = static_cast<std::size_t>(offset);
    }
  }

  void format(Body b) {
    const std::string_view s = text(b);
    const std::size_t colon = s.find(':');
    if (colon == std::string_view::npos || colon == 0) fail("format without a 'name:' prefix");
    if (colon > kMaxNameLength)
      fail("format name of " + std::to_string(colon) + " bytes, longer than " +
           std::to_string(kMaxNameLength));
    const std::string_view body = s.substr(colon + 1);
    const std::size_t fields = static_cast<std::size_t>(std::count(body.begin(), body.end(), ';')) + 1;
    charge(kEntryBytes + sizeof(UlogFormat) + 2 * heap(colon) + fields * sizeof(UlogField));
    UlogFormat f{std::string(s.substr(0, colon)), {}};
    f.fields.reserve(fields);
    for (std::string_view rest = body; !rest.empty();) {
      const std::size_t semicolon = std::min(rest.find(';'), rest.size());
      if (semicolon > 0) {
        std::optional<UlogField> field = parse_field(rest.substr(0, semicolon));
        if (!field)
          fail("format '" + printable(f.name) + "': malformed field '" +
               printable(rest.substr(0, semicolon)) + "'");
        if (std::max(field->name.size(), field->type.size()) > kMaxNameLength)
          fail("format '" + printable(f.name) + "': field '" + printable(rest.substr(0, semicolon)) +
               "' has a name of " + std::to_string(std::max(field->name.size(), field->type.size())) +
               " bytes, longer than " + std::to_string(kMaxNameLength));
        charge(heap(field->name.size()) + heap(field->type.size()));
        f.fields.push_back(std::move(*field));
      }
      rest.remove_prefix(std::min(semicolon + 1, rest.size()));
    }
    if (f.fields.empty()) fail("format '" + printable(f.name) + "' has no fields");
    // A layout depends only on formats defined when it was made: a new name changes none, a
    // redefinition may change any (laid-out subscriptions keep theirs).
    if (out_.formats.contains(f.name)) layouts_.clear();
    std::string name = f.name;
    out_.formats.insert_or_assign(std::move(name), std::move(f));
  }

  // The size of a field: n elements of a basic type or of a format.
  std::size_t field_size(const UlogField& f, Stack& stack) {
    const std::size_t n = f.array_length.value_or(1);
    if (const BasicType* t = basic_type(f.type)) return n * t->size;
    if (n == 0) {  // no data: the type is looked up but not laid out
      if (!out_.formats.contains(f.type)) undefined(f.type, stack);
      return 0;
    }
    return n * layout(f.type, stack).size;
  }

  // Appends the columns of `f`, placed at `offset`, and advances `offset` past it. The size,
  // the number of columns, their names' length and their memory are checked before any
  // column is made, so a huge array or a deep nesting fails without allocating.
  void append_field(const UlogField& f, std::size_t& offset, std::vector<UlogColumn>& columns, Stack& stack) {
    const std::size_t size = field_size(f, stack);
    const std::string_view where = stack.empty() ? std::string_view(f.name) : stack.back();
    if (offset + size > kMaxRowSize)
      fail("format '" + printable(where) + "' is larger than a data message can hold (" +
           std::to_string(kMaxRowSize) + " bytes)");
    const std::size_t n = f.array_length.value_or(1);
    const BasicType* t = basic_type(f.type);
    if (f.name.starts_with("_padding") || size == 0 || (t && t->type == UlogType::Char)) {
      offset += size;  // no data, or a string: not a column
      return;
    }
    const Layout* l = t ? nullptr : &layout(f.type, stack);
    const std::size_t per_element = t ? 1 : l->columns.size();
    if (per_element == 0) {
      offset += size;
      return;
    }
    if (per_element > (kMaxColumns - columns.size()) / n)
      fail("format '" + printable(where) + "' has more than " + std::to_string(kMaxColumns) +
           " columns (at field '" + printable(f.name) + "')");
    const auto element_length = [&](std::size_t i) {
      return f.name.size() + (f.array_length ? 2 + digits(i) : 0);
    };
    if (const std::size_t longest = element_length(n - 1) + (l ? 1 + l->longest_name : 0);
        longest > kMaxColumnNameLength)
      fail("format '" + printable(where) + "': a column name of " + std::to_string(longest) +
           " bytes (field '" + printable(f.name) + "'), longer than " + std::to_string(kMaxColumnNameLength));
    std::size_t bytes = n * per_element * sizeof(UlogColumn);
    for (std::size_t i = 0; i < n; ++i)
      if (t)
        bytes += heap(element_length(i));
      else
        for (const UlogColumn& c : l->columns) bytes += heap(element_length(i) + 1 + c.name.size());
    charge(bytes);
    const auto element = [&](std::size_t i) {
      return f.array_length ? f.name + '[' + std::to_string(i) + ']' : f.name;
    };
    if (t) {
      for (std::size_t i = 0; i < n; ++i) columns.push_back({element(i), t->type, offset + i * t->size});
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const std::string prefix = element(i) + '.';
        for (const UlogColumn& c : l->columns)
          columns.push_back({prefix + c.name, c.type, offset + i * l->size + c.offset});
      }
    }
    offset += size;
  }

  // Laid out once per format (until a format message changes the set): the work and memory
  // stay linear in the formats' text and the row size, however the nesting multiplies.
  const Layout& layout(std::string_view type, Stack& stack) {
    if (const auto it = layouts_.find(std::string(type)); it != layouts_.end()) return it->second;
    const auto f = out_.formats.find(type);
    if (f == out_.formats.end()) undefined(type, stack);
    if (std::find(stack.begin(), stack.end(), type) != stack.end())
      fail("format '" + printable(type) + "' contains itself (through '" + printable(stack.back()) + "')");
    if (stack.size() >= kMaxNesting)
      fail("formats nested deeper than " + std::to_string(kMaxNesting) + " levels");
    stack.push_back(f->first);
    Layout l;
    for (const UlogField& field : f->second.fields) append_field(field, l.size, l.columns, stack);
    stack.pop_back();
    l.bytes = l.columns.size() * sizeof(UlogColumn);
    for (const UlogColumn& c : l.columns) {
      l.longest_name = std::max(l.longest_name, c.name.size());
      l.bytes += heap(c.name.size());
    }
    charge(kEntryBytes + heap(f->first.size()));  // the cache's entry
    return layouts_.emplace(f->first, std::move(l)).first->second;
  }

  [[noreturn]] void undefined(std::string_view type, const Stack& stack) const {
    fail("undefined type '" + printable(type) + "'" +
         (stack.empty() ? "" : " in format '" + printable(stack.back()) + "'"));
  }

  // The key ("type name") and value of an I, M, P or Q message (after their first bytes).
  std::pair<std::string, UlogValue> key_value(Body b) {
    need(b, 1, "key-value");
    const std::size_t key_length = b[0];
    if (1 + key_length > b.size())
      fail("key of " + std::to_string(key_length) + " bytes runs past its message");
    const std::optional<UlogField> key = parse_field(text(b.subspan(1, key_length)));
    if (!key) fail("malformed key '" + printable(text(b.subspan(1, key_length))) + "'");
    const Body value = b.subspan(1 + key_length);
    charge(kEntryBytes + sizeof(UlogValue) + 2 * heap(key->name.size()));  // stored, and a copy
    if (key->type == "char") {
      charge(heap(value.size()));
      return {key->name, std::string(text(value))};
    }
    // Decoded straight from the value: a nested type through its (cached) layout, no columns
    // named for it.
    Stack stack;
    const std::size_t size = field_size(*key, stack), n = key->array_length.value_or(1);
    if (value.size() != size)
      fail("value of '" + printable(key->name) + "' has " + std::to_string(value.size()) +
           " bytes, its type " + std::to_string(size));
    const BasicType* t = basic_type(key->type);
    if (t && !key->array_length) return {key->name, decode(t->type, value.data())};
    std::vector<double> values;
    if (t) {
      charge(n * sizeof(double));
      values.reserve(n);
      for (std::size_t i = 0; i < n; ++i) values.push_back(decode(t->type, &value[i * t->size]));
    } else if (n > 0) {
      const Layout& l = layout(key->type, stack);
      charge(n * l.columns.size() * sizeof(double));  // at most one per byte of the value
      values.reserve(n * l.columns.size());
      for (std::size_t i = 0; i < n; ++i)
        for (const UlogColumn& c : l.columns) values.push_back(decode(c.type, &value[i * l.size + c.offset]));
    }
    return {key->name, std::move(values)};
  }

  void info_multi(Body b) {
    need(b, 2, "multi information");
    auto [key, value] = key_value(b.subspan(1));
    auto& lists = out_.info_multi[key];
    if (b[0] != 0 && !lists.empty())  // is_continued: part of the previous value
      lists.back().push_back(std::move(value));
    else
      lists.push_back({std::move(value)});
  }

  double number(const std::string& name, const UlogValue& value) const {
    const double* x = std::get_if<double>(&value);
    if (!x) fail("parameter '" + printable(name) + "' is not a number");
    return *x;
  }

  void parameter(Body b) {
    auto [name, value] = key_value(b);
    const double x = number(name, value);
    if (in_data_) {
      charge(sizeof(UlogParameterChange));
      out_.parameter_changes.push_back({last_t_us_, std::move(name), x});
    } else {
      out_.parameters.insert_or_assign(std::move(name), x);
    }
  }

  void default_parameter(Body b) {
    need(b, 2, "default parameter");
    const auto [name, value] = key_value(b.subspan(1));
    const double x = number(name, value);
    if (b[0] & 1u) out_.default_parameters_system.insert_or_assign(name, x);
    if (b[0] & 2u) out_.default_parameters_setup.insert_or_assign(name, x);
  }

  void subscribe(Body b) {
    need(b, 4, "subscription");
    const std::uint16_t msg_id = load<std::uint16_t>(&b[1]);
    const std::string_view name = text(b.subspan(3));
    if (state(msg_id) != kNoSubscription) fail("msg_id " + std::to_string(msg_id) + " subscribed twice");
    const auto f = out_.formats.find(name);
    if (f == out_.formats.end()) fail("subscription to undefined format '" + printable(name) + "'");
    if (out_.topics.size() >= kMaxSubscriptions)
      fail("more than " + std::to_string(kMaxSubscriptions) + " subscriptions");
    Stack stack;
    const Layout& l = layout(name, stack);
    // The topic's own copy of the columns, its entry and the msg_id table growing to it.
    charge(
        l.bytes + sizeof(UlogTopic) + heap(name.size()) + 2 * sizeof(std::size_t) +
        (msg_id >= subscription_.size() ? (msg_id + 1u - subscription_.size()) * sizeof(std::int32_t) : 0));
    UlogTopic t{.name = std::string(name),
                .multi_id = b[0],
                .msg_id = msg_id,
                .columns = l.columns,
                .row_size = l.size,
                .format_size = l.size,
                .rows = {},
                .timestamp_column = 0};
    const auto ts = std::find_if(t.columns.begin(), t.columns.end(),
                                 [](const UlogColumn& c) { return c.name == "timestamp"; });
    if (ts == t.columns.end() || (ts->type != UlogType::UInt64 && ts->type != UlogType::UInt32 &&
                                  ts->type != UlogType::UInt16 && ts->type != UlogType::UInt8))
      fail("format '" + printable(name) + "' has no unsigned integer timestamp field");
    t.timestamp_column = static_cast<std::size_t>(ts - t.columns.begin());
    // The writer leaves out a trailing padding field (spec: "Padding"): data may be shorter.
    // Stored without it: a row in memory is never larger than its message in the file.
    std::size_t padding = 0;
    for (auto it = f->second.fields.rbegin();
         it != f->second.fields.rend() && it->name.starts_with("_padding"); ++it)
      padding += field_size(*it, stack);
    t.row_size = l.size - padding;
    subscription_.resize(std::max<std::size_t>(subscription_.size(), msg_id + 1u), kNoSubscription);
    subscription_[msg_id] = static_cast<std::int32_t>(out_.topics.size());
    out_.topics.push_back(std::move(t));
  }

  // The topic index of a msg_id, or kNoSubscription, kUnsubscribed.
  std::int32_t state(std::uint16_t msg_id) const {
    return msg_id < subscription_.size() ? subscription_[msg_id] : kNoSubscription;
  }

  void unsubscribe(Body b) {
    need(b, 2, "remove subscription");
    const std::uint16_t msg_id = load<std::uint16_t>(b.data());
    if (state(msg_id) < 0) fail("removing msg_id " + std::to_string(msg_id) + ", which has no subscription");
    subscription_[msg_id] = kUnsubscribed;
  }

  void data(Body b) {
    need(b, 2, "data");
    const std::uint16_t msg_id = load<std::uint16_t>(b.data());
    const std::int32_t k = state(msg_id);
    if (k < 0)
      fail("data for msg_id " + std::to_string(msg_id) +
           (k == kUnsubscribed ? ", which was unsubscribed" : ", which has no subscription"));
    UlogTopic& t = out_.topics[static_cast<std::size_t>(k)];
    const Body row = b.subspan(2);
    const std::size_t min = t.row_size;
    if (row.size() < min || row.size() > t.format_size)
      fail("data for '" + printable(t.name) + "' of " + std::to_string(row.size()) + " bytes, its format " +
           (min == t.format_size ? std::to_string(min)
                                 : std::to_string(min) + ".." + std::to_string(t.format_size)));
    charge(min);  // trailing padding, logged or not, is not kept
    t.rows.insert(t.rows.end(), row.begin(), row.begin() + static_cast<std::ptrdiff_t>(min));
    const UlogColumn& ts = t.columns[t.timestamp_column];
    if (ts.type == UlogType::UInt64) last_t_us_ = std::max(last_t_us_, load<std::uint64_t>(&row[ts.offset]));
  }

  void logged(bool tagged, Body b) {
    const std::size_t head = tagged ? 11 : 9;  // level, [tag,] timestamp
    need(b, head, tagged ? "tagged logged string" : "logged string");
    if (b[0] < '0' || b[0] > '7') fail("log level " + hex(b[0]) + " is not '0'..'7'");
    charge(sizeof(UlogLogMessage) + heap(b.size() - head));
    out_.messages.push_back(
        {.t_us = load<std::uint64_t>(&b[tagged ? 3 : 1]),
         .level = b[0] - '0',
         .tag = tagged ? std::optional<std::uint16_t>(load<std::uint16_t>(&b[1])) : std::nullopt,
         .text = std::string(text(b.subspan(head)))});
  }

  std::string file_;
  Body b_;
  UlogOptions options_;
  UlogFile out_;
  std::size_t pos_ = 0;  // the next message
  std::size_t at_ = 0;   // the message being read: the offset errors name
  bool in_data_ = false;
  std::uint64_t last_t_us_ = 0;
  std::vector<std::int32_t> subscription_;  // by msg_id: see state()
  std::size_t limit_;                       // the memory budget: see kMemoryPerFileByte
  std::size_t used_ = 0;                    // charged so far
  std::unordered_map<std::string, Layout> layouts_;
};

}  // namespace

const UlogColumn* UlogTopic::find(std::string_view column) const {
  for (const UlogColumn& c : columns)
    if (c.name == column) return &c;
  return nullptr;
}

std::vector<double> UlogTopic::column(std::string_view column) const {
  const UlogColumn* c = find(column);
  if (!c) throw std::out_of_range("topic " + name + " has no column " + std::string(column));
  std::vector<double> v(size());
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = decode(c->type, &rows[k * row_size + c->offset]);
  return v;
}

std::vector<double> UlogTopic::timestamp_us() const {
  const UlogColumn& c = columns.at(timestamp_column);
  std::vector<double> t = column(c.name);
  if (c.type == UlogType::UInt64) return t;
  const double wrap = std::ldexp(1.0, 8 * static_cast<int>(size_of(c.type)));
  const double unit_us = c.type == UlogType::UInt8 ? 1000.0 : 1.0;  // the uint8 form counts ms
  double raw_before = 0.0, wraps = 0.0;
  for (double& x : t) {
    if (x < raw_before) wraps += wrap;
    raw_before = x;
    x = (x + wraps) * unit_us;
  }
  return t;
}

const UlogTopic* UlogFile::topic(std::string_view name, std::uint8_t multi_id) const {
  for (const UlogTopic& t : topics)
    if (t.name == name && t.multi_id == multi_id) return &t;
  return nullptr;
}

UlogFile read_ulog(const fs::path& file, const UlogOptions& options) {
  // Never opened unless a regular file (links followed): a FIFO would block, a device such as
  // /dev/zero never end.
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (!fs::exists(status)) throw FormatError(file.string() + ": no such file");
  if (!fs::is_regular_file(status)) throw FormatError(file.string() + ": not a regular file");
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw FormatError(file.string() + ": cannot open");
  // The one allocation the size of the file (its real size, not one it declares inside).
  const std::streamoff size = in.tellg();
  if (size < 0) throw FormatError(file.string() + ": cannot tell its size");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!in) throw FormatError(file.string() + ": read failed");
  return read_ulog(bytes, file.string(), options);
}

UlogFile read_ulog(std::span<const std::uint8_t> bytes, const std::string& name, const UlogOptions& options) {
  return Parser(bytes, name, options).run();
}

}  // namespace uavkf::io
