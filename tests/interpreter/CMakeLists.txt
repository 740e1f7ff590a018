# tests for interpreter
