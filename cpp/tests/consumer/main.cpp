#include <legofn/core/version.hpp>

#include <iostream>

int main() {
  std::cout << legofn::version() << "\n";
  return 0;
}
