// Fixture for nav_purity_detects_violations: every rule broken once. Never compiled.
#include <boost/asio.hpp>
#include <sqlite3.h>
#include <nlohmann/json.hpp>
#include <thread>
void f() { auto t = std::chrono::steady_clock::now(); std::thread th([] {}); time(nullptr); }
