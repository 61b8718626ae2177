#include "pipelines/cli/image_codec.hpp"

#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>  // the flag values only: nothing of libopencv_imgcodecs is linked
#include <string>

#include "base/error.hpp"

namespace mimic::cli {

namespace {

using Decode = bool (*)(const unsigned char*, std::size_t, int, cv::Mat*, std::string*) noexcept;
using Encode = bool (*)(const char*, const cv::Mat*, const std::vector<int>*,
                        std::vector<unsigned char>*, std::string*) noexcept;

struct Codecs {
  Decode decode = nullptr;
  Encode encode = nullptr;
};

// The module of this build tree when it is there (a build that is not installed), else the
// installed one. Loaded once, kept for the life of the process.
const Codecs& codecs() {
  static Codecs c;
  static std::string failure;
  static std::once_flag once;
  std::call_once(once, [] {
    std::error_code ec;
    const std::string path = std::filesystem::exists(MIMIC_BUILD_CODECS, ec)
                                 ? std::string(MIMIC_BUILD_CODECS)
                                 : std::string(MIMIC_INSTALL_CODECS);
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      failure = "cannot load OpenCV's image codecs (" + (why ? std::string(why) : path) +
                "); is mimic installed whole (make install)?";
      return;
    }
    c.decode = reinterpret_cast<Decode>(dlsym(handle, "mimic_codecs_decode"));
    c.encode = reinterpret_cast<Encode>(dlsym(handle, "mimic_codecs_encode"));
    if (!c.decode || !c.encode) {
      failure = path + ": not mimic's image codec module (mimic_codecs_decode/encode missing)";
      c = {};
    }
  });
  if (!c.decode) throw Error(failure);
  return c;
}

}  // namespace

cv::Mat decode_image(std::string_view bytes) {
  cv::Mat out;
  std::string error;
  if (!codecs().decode(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(),
                       cv::IMREAD_COLOR, &out, &error))
    throw Error("decoding an image: " + error);
  return out;
}

std::vector<unsigned char> encode_jpeg(const cv::Mat& bgr, int quality) {
  std::vector<unsigned char> out;
  const std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, quality};
  std::string error;
  if (!codecs().encode(".jpg", &bgr, &params, &out, &error))
    throw Error("encoding a JPEG image: " + error);
  return out;
}

}  // namespace mimic::cli
