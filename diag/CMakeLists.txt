# Header-only: SourceLocation and Diagnostic, usable by every module.
pivot_library(diag INTERFACE)
