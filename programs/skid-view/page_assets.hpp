// The page's files (programs/skid-view/web/), compiled into skid-view at build time
// (embed_assets.cmake):
// the page needs no network and no files beside the binary.
#pragma once
#include <string_view>

namespace skid::view {

struct PageAsset {
  std::string_view path;          // "/", "/view.js", ...
  std::string_view content_type;
  std::string_view body;
};

// nullptr for a path that is not one of the page's files.
const PageAsset* find_page_asset(std::string_view path);

}  // namespace skid::view
