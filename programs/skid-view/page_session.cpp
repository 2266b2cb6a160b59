#include "skid-view/page_session.hpp"

#include "skid-view/status_json.hpp"
#include "skid-view/view_hub.hpp"

namespace skid::view {

void PageSession::on_open() {
  send_text(hub_.hello_message());
  send_text(hub_.trail_message());
  send_text(hub_.link().connected && !hub_.latest_page_message().empty() ? hub_.latest_page_message()
                                                                         : page_link_message(hub_.link()));
}

void PageSession::on_closed() { hub_.remove(this); }

}  // namespace skid::view
