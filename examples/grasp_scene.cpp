// SPDX-License-Identifier: MIT
// Placeholder, being written (H-sim).
int main() { return 0; }
