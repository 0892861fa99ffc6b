#pragma once
namespace flexdem {
/// Project version, e.g. "0.1.0".
const char* version();
/// Git commit the binary was built from ("unknown" outside a checkout; "-dirty" suffix when the
/// work tree had uncommitted changes at build time).
const char* git_commit();
}  // namespace flexdem
