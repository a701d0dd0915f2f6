# Core sensors of the Kobuki base, one message per feedback packet (50 Hz).
Header header

uint8 BUMPER_RIGHT=1
uint8 BUMPER_CENTRE=2
uint8 BUMPER_LEFT=4
uint8 WHEEL_DROP_RIGHT=1
uint8 WHEEL_DROP_LEFT=2
uint8 CLIFF_RIGHT=1
uint8 CLIFF_CENTRE=2
uint8 CLIFF_LEFT=4
uint8 BUTTON_0=1
uint8 BUTTON_1=2
uint8 BUTTON_2=4
uint8 CHARGER_DISCHARGING=0
uint8 CHARGER_DOCKING_CHARGED=2
uint8 CHARGER_DOCKING_CHARGING=6
uint8 CHARGER_ADAPTER_CHARGED=18
uint8 CHARGER_ADAPTER_CHARGING=22
uint8 OVER_CURRENT_LEFT=1
uint8 OVER_CURRENT_RIGHT=2

uint16 time_stamp        # firmware clock [ms], wraps every 65.536 s
uint8 bumper             # BUMPER_* bits
uint8 wheel_drop         # WHEEL_DROP_* bits
uint8 cliff              # CLIFF_* bits
uint16 left_encoder      # wrapping tick counter [ticks]
uint16 right_encoder     # wrapping tick counter [ticks]
int8 left_pwm            # [%]
int8 right_pwm           # [%]
uint8 buttons            # BUTTON_* bits
uint8 charger            # CHARGER_* code
float32 battery_voltage  # [V]
uint8 over_current       # OVER_CURRENT_* bits
uint16[3] cliff_adc      # right, centre, left cliff sensor readings [ADC digits], 0 if not sent
uint8[2] motor_current   # left, right [10 mA], 0 if not sent
