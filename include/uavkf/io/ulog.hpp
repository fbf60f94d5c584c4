#pragma once
// PX4 ULog files, read as the PX4 "ULog File Format" specification describes them
// (docs.px4.io/main/en/dev_log/ulog_file_format; cross-checked against PX4/pyulog core.py).
// A file is a 16-byte header (magic 55 4C 6F 67 01 12 35, version, start time in µs) and a
// stream of messages, each a 3-byte header (uint16 body size, uint8 type) and its body, all
// little endian:
//   B  flag bits, the first message: compat and incompat flags, offsets of appended data
//   F  a format "name:type field;type[n] field;...": basic types, fixed arrays, other formats
//      (nested, also before their definition); fields named _padding* carry no data
//   I  information (key "type name", value), M the same with several values per key
//   P  a parameter (int32_t or float), Q a default parameter (bit 0 system, bit 1 setup)
//   A  subscription: a format name, its instance (multi_id) and the msg_id of its data; R ends it
//   D  one sample of a subscription; L logged text, C the same with a tag
//   S  sync marker, O dropout (lost data, in ms)
// The Definitions section ends at the first A, L or C; a P after it is a parameter change.
//
// read_ulog reads the file in one pass. A topic's samples stay in their binary rows, without
// trailing padding (never more bytes than the file holds); a column is decoded into doubles
// when asked for (8 bytes per sample, a sample at least 6 bytes of the file).
//
// Hostile files: the memory the reader allocates is charged before it is allocated and is at
// most 8 bytes per byte of the file plus 8 MiB (vector growth may hold up to twice that);
// beyond it, an error at the message that would exceed it. The limits behind it, each an
// error at its message: a format, field or type name of at most 255 bytes, a flattened column
// name of at most 512, at most 4096 columns in a format, formats nested at most 32 deep, a
// row at most 65533 bytes (a data message), at most 1024 subscriptions.
//
// Conformance: unknown incompat flag bits are refused, as the spec requires. Its rule for a log
// that stops abruptly (drop the unfinished last message) is the default, with the offset kept
// in UlogFile::truncated_at; UlogOptions::reject_truncated makes it an error. A message type
// the spec does not define is an error (in practice corruption) unless skip_unknown_types asks
// for the spec's forward-compatibility rule (skip it). There is no resynchronisation at sync
// messages: corruption is an error, never a guess. Errors are FormatError "FILE: offset N:
// reason", N the byte offset of the message at fault (0 for the file header).
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "uavkf/io/error.hpp"

namespace uavkf::io {

/// The basic types of a format; bool reads as 0 or 1.
enum class UlogType : std::uint8_t {
  Int8,
  UInt8,
  Int16,
  UInt16,
  Int32,
  UInt32,
  Int64,
  UInt64,
  Float,
  Double,
  Bool,
  Char
};

/// One field of a format definition: `type name`, or `type[n] name` for a fixed array.
struct UlogField {
  std::string type;  ///< a basic type ("float") or the name of another format
  std::optional<std::size_t> array_length;
  std::string name;
};

struct UlogFormat {
  std::string name;
  std::vector<UlogField> fields;
};

/// One scalar of a subscribed format, flattened: nested fields joined by '.', array elements
/// as name[i] ("q[0]", "esc[2].esc_rpm"). Padding and char (string) fields are not columns.
struct UlogColumn {
  std::string name;
  UlogType type;
  std::size_t offset;  ///< in the row
};

/// One subscription (a topic instance) and its samples.
struct UlogTopic {
  std::string name;
  std::uint8_t multi_id = 0;  ///< instance: 0 for the first sensor of a kind, 1 for the next
  std::uint16_t msg_id = 0;
  std::vector<UlogColumn> columns;
  /// Bytes kept per sample: the format's size without its trailing padding (which the writer
  /// may leave out and which holds no column), so the rows never outgrow the file.
  std::size_t row_size = 0;
  std::size_t format_size = 0;     ///< the format's size, with trailing padding
  std::vector<std::uint8_t> rows;  ///< the samples' bytes, row_size each
  std::size_t timestamp_column = 0;

  std::size_t size() const { return row_size == 0 ? 0 : rows.size() / row_size; }
  const UlogColumn* find(std::string_view column) const;
  /// The column's values, one per sample; std::out_of_range if the topic has no such column.
  std::vector<double> column(std::string_view column) const;
  /// `timestamp` in µs. The spec allows narrower types than uint64 (uint8 counting ms): those
  /// are unwrapped, assuming no gap of a whole wrap period.
  std::vector<double> timestamp_us() const;
};

/// An I, M, P or Q value: a number (any scalar type), a string (char[n]) or the flattened
/// scalars of an array or nested format.
using UlogValue = std::variant<double, std::string, std::vector<double>>;

struct UlogParameterChange {
  std::uint64_t t_us;  ///< the latest data timestamp before it
  std::string name;
  double value;
};

struct UlogLogMessage {
  std::uint64_t t_us;
  int level;  ///< 0 emergency, 1 alert, 2 critical, 3 error, 4 warning, 5 notice, 6 info, 7 debug
  std::optional<std::uint16_t> tag;  ///< C messages only
  std::string text;
};

struct UlogDropout {
  std::uint64_t t_us;  ///< the latest data timestamp before it
  std::uint16_t duration_ms;
};

struct UlogFile {
  std::uint8_t version = 0;
  std::uint64_t start_us = 0;                    ///< the header's timestamp
  std::array<std::uint8_t, 8> compat_flags{};    ///< bit 0 of [0]: has default parameters
  std::array<std::uint8_t, 8> incompat_flags{};  ///< bit 0 of [0]: has appended data
  std::vector<std::uint64_t> appended_offsets;   ///< where appended data starts, if any
  std::map<std::string, UlogFormat, std::less<>> formats;
  std::vector<UlogTopic> topics;  ///< in subscription order
  std::map<std::string, UlogValue, std::less<>> info;
  /// M messages: per key, one list per value, a value split over messages (is_continued) in one.
  std::map<std::string, std::vector<std::vector<UlogValue>>, std::less<>> info_multi;
  std::map<std::string, double, std::less<>> parameters;  ///< values of the Definitions section
  std::vector<UlogParameterChange> parameter_changes;     ///< P messages in the Data section
  std::map<std::string, double, std::less<>> default_parameters_system;
  std::map<std::string, double, std::less<>> default_parameters_setup;
  std::vector<UlogLogMessage> messages;
  std::vector<UlogDropout> dropouts;
  /// Offset of a last message cut off by the end of the file (dropped).
  std::optional<std::size_t> truncated_at;

  /// The subscription of `name` with that instance, or null.
  const UlogTopic* topic(std::string_view name, std::uint8_t multi_id = 0) const;
};

struct UlogOptions {
  /// A last message cut off by the end of the file (a size field running past it): an error
  /// at its offset instead of the spec's "drop it".
  bool reject_truncated = false;
  /// Skip messages of a type the spec does not define (its forward-compatibility rule) instead
  /// of failing on them.
  bool skip_unknown_types = false;
};

/// Reads a whole ULog file. Throws FormatError "FILE: offset N: reason" for a file that is not
/// a ULog or is malformed: a size too small for its message type, a format that is circular,
/// nested deeper than 32 levels, larger than a message or naming an undefined type, a
/// subscription without a `timestamp` field, data for an unknown msg_id or of the wrong size;
/// or one beyond the limits above (names, columns, subscriptions, memory).
UlogFile read_ulog(const std::filesystem::path& file, const UlogOptions& options = {});

/// The same for a log in memory; `name` stands for the file in errors.
UlogFile read_ulog(std::span<const std::uint8_t> bytes, const std::string& name,
                   const UlogOptions& options = {});

}  // namespace uavkf::io
