// Wire formats (docs/protocol.md): encode, decode, validate. Placeholder until issue 3.
#pragma once
