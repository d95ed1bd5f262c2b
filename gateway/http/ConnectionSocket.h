#pragma once
// The socket under a civetweb connection. civetweb 1.15 does not hand it out, and
// reading a WebSocket's client frames ourselves (gateway/http/WebSocketReader.h)
// needs it: it is found among this process's descriptors by the connection's
// addresses, which name one TCP connection.
#include <string>

namespace tessera::http {

// The descriptor of the TCP socket whose local port is `local_port` and whose peer
// is `remote_address` (numeric, as civetweb writes it) and `remote_port`; -1 when
// there is none.
int FindConnectionSocket(int local_port, const std::string& remote_address, int remote_port);

}  // namespace tessera::http
