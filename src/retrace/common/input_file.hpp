#pragma once
// Input files read with their memory bounded before anything is allocated: text files (JSON,
// YAML, CSV) under a size cap (YAML parsed, its duplicate keys and the size its aliases expand to
// checked, in retrace/config/yaml.hpp), images checked by their header (against the calibration and
// a pixel cap) before they are decoded. Every error is an InputError naming the file, the field or
// line, and what was expected; no library exception text reaches the user without the file.
#include "retrace/common/config.hpp"

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace retrace {

/// An image whose header gives a size other than the one expected or beyond the caps: unlike
/// an unreadable file (skipped and counted by teach), this is refused.
class ImageSizeError : public InputError {
 public:
  using InputError::InputError;
};

/// Size caps of the text files commands read (a real one is far smaller).
inline constexpr size_t kMaxConfigBytes = size_t{1} << 20;       ///< config YAML, scenario YAML
inline constexpr size_t kMaxCalibrationBytes = size_t{1} << 20;  ///< calibration.json, sensor.yaml
/// Nodes a YAML document may hold once its aliases are expanded (a billion-laughs file is
/// refused by this count, before any consumer walks it).
inline constexpr size_t kMaxYamlNodes = 200000;

/// The largest image any command decodes: sides up to 8192 pixels, 4096 x 4096 pixels in all.
inline constexpr int kMaxImageSide = 8192;
inline constexpr int64_t kMaxImagePixels = int64_t{4096} * 4096;

/// Reads a whole regular file of at most `max_bytes`; `what` names it in errors ("calibration").
/// Refuses a missing file, a folder, a device or FIFO, a symbolic-link loop and a larger file
/// (its size and the cap named) before reading.
std::string read_text_file(const std::filesystem::path& file, const std::string& what,
                           size_t max_bytes);

/// Size of `file` checked against `max_bytes` (as read_text_file, without reading it).
uintmax_t check_input_file(const std::filesystem::path& file, const std::string& what,
                           uintmax_t max_bytes);

/// Width and height from an image file's header (PNG, JPEG, BMP), without decoding it; nothing
/// when the file is not one of those formats or its header is cut short.
std::optional<cv::Size> image_header_size(const std::filesystem::path& file);

/// Decodes an image after checking its header: the file must be a PNG, JPEG or BMP within
/// kMaxImageSide / kMaxImagePixels and, when `expected` is given, of that size (`expected_what`
/// says where the size comes from: "calibration.json camera.width x camera.height"). `flags` as
/// cv::imread. An unreadable or mis-sized file is an InputError naming it.
cv::Mat read_image(const std::filesystem::path& file, int flags,
                   const std::optional<cv::Size>& expected = std::nullopt,
                   const std::string& expected_what = {});

/// Throws InputError unless `w` x `h` is within the image caps; `what` names the source.
void check_image_dimensions(int64_t w, int64_t h, const std::string& what);

/// A filesystem_error, cv::Exception, YAML or JSON exception turned into one line without the
/// library's internals ("file: permission denied"); other exceptions give their what().
std::string describe_exception(const std::exception& e);

}  // namespace retrace
