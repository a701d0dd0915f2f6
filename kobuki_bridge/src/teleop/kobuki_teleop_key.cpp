// kobuki_teleop_key: drive the base from the keyboard. Publishes cmd_vel at a steady rate so the
// bridge's watchdog stays fed while a key-selected velocity is held; stops on exit.
//
//   w / x   faster / slower forward      a / d   turn more left / right
//   space/s stop                         q, Ctrl-C, Esc  quit
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include <geometry_msgs/Twist.h>
#include <ros/ros.h>

namespace {
// Puts the terminal in raw mode for the lifetime of the object.
class RawTerminal {
 public:
  RawTerminal() {
    if (!isatty(STDIN_FILENO) || tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO | ISIG);
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    ok_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~RawTerminal() {
    if (ok_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  bool ok() const { return ok_; }

 private:
  termios saved_{};
  bool ok_ = false;
};

double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }
}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "kobuki_teleop_key", ros::init_options::NoSigintHandler);
  ros::NodeHandle nh, pnh("~");
  double linear_step, angular_step, max_linear, max_angular, rate;
  pnh.param("linear_step", linear_step, 0.05);   // [m/s]
  pnh.param("angular_step", angular_step, 0.2);  // [rad/s]
  pnh.param("max_linear", max_linear, 0.4);      // [m/s]
  pnh.param("max_angular", max_angular, 1.5);    // [rad/s]
  pnh.param("rate", rate, 10.0);                 // [Hz]
  if (!(rate > 0.0)) {
    ROS_WARN("~rate must be > 0; using 10 Hz");
    rate = 10.0;
  }
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 1);

  RawTerminal terminal;
  if (!terminal.ok()) {
    ROS_ERROR(
        "kobuki_teleop_key needs an interactive terminal on stdin (run it with rosrun, or launch-prefix "
        "\"xterm -e\")");
    return 1;
  }
  std::printf("Kobuki keyboard teleop on %s\r\n  w/x: faster/slower  a/d: left/right  space or s: stop  q: quit\r\n",
              pub.getTopic().c_str());

  geometry_msgs::Twist twist;
  ros::Rate loop(rate);
  bool quit = false;
  while (ros::ok() && !quit) {
    pollfd pfd{STDIN_FILENO, POLLIN, 0};
    char key = 0;
    if (poll(&pfd, 1, 0) > 0 && read(STDIN_FILENO, &key, 1) == 1) {
      switch (key) {
        case 'w':
          twist.linear.x += linear_step;
          break;
        case 'x':
          twist.linear.x -= linear_step;
          break;
        case 'a':
          twist.angular.z += angular_step;
          break;
        case 'd':
          twist.angular.z -= angular_step;
          break;
        case ' ':
        case 's':
          twist = geometry_msgs::Twist();
          break;
        case 'q':
        case 3:   // Ctrl-C
        case 27:  // Esc
          quit = true;
          break;
        default:
          break;
      }
      twist.linear.x = clampAbs(twist.linear.x, max_linear);
      twist.angular.z = clampAbs(twist.angular.z, max_angular);
      std::printf("\rlinear %+.2f m/s  angular %+.2f rad/s   ", twist.linear.x, twist.angular.z);
      std::fflush(stdout);
    }
    if (quit) break;
    pub.publish(twist);
    ros::spinOnce();
    loop.sleep();
  }
  pub.publish(geometry_msgs::Twist());  // leave the base stopped
  ros::Duration(0.1).sleep();
  std::printf("\r\n");
  ros::shutdown();
  return 0;
}
