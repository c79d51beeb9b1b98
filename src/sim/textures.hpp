#pragma once
// Procedural textures with natural-looking detail for corner features, generated from a seed.
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

namespace retrace::sim {

/// Texture styles: office (painted wall with fittings), plain (texture-poor corridor wall),
/// concrete, wood, metal, crate, door, floor, ceiling, poster (high-contrast picture).
/// Returns an 8-bit BGR image of `width` x `height`; same arguments, same pixels.
cv::Mat make_texture(const std::string& style, uint64_t seed, int width, int height);

/// FNV-1a hash: stable across platforms and runs (std::hash is not).
uint64_t stable_hash(const std::string& s);

/// Metres covered by one repetition of a style's texture (horizontal, vertical).
cv::Size2d texture_extent(const std::string& style);

}  // namespace retrace::sim
