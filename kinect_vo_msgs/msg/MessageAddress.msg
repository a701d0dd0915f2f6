# Debug only: the in-memory address of a message a nodelet published or received, so a test can prove that
# a subscriber in the same manager got the very object the publisher published (zero-copy).
std_msgs/Header header   # the stamp of the message the address belongs to
string topic             # resolved topic of that message
uint64 address           # address of the message object in the manager's memory
