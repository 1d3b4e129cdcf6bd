; The wmm mission language: keywords, names by what they name, quantities with their units.

[
  "mission"
  "robot"
  "scene"
  "period"
  "actuator"
  "control"
  "operational"
  "weight"
  "blend"
  "slow_down"
  "alpha_max"
  "takeover"
  "margin"
  "dwell"
  "contact"
  "at"
  "constraint"
  "default"
  "always"
  "gain"
  "activate"
  "release"
  "filter_gain"
  "when"
  "param"
  "task"
  "final"
  "move"
  "to"
  "via"
  "along"
  "tangent"
  "normal"
  "by"
  "trapezoid"
  "limits"
  "vmax"
  "amax"
  "wmax"
  "wamax"
  "push"
  "gains"
  "kp"
  "ki"
  "teleop"
  "use"
  "ignore"
  "carry"
  "none"
  "within"
  "of"
  "on"
  "for"
  "signal"
  "armijo"
] @keyword

(hold) @keyword

["and" "or" "not"] @keyword.operator

[(done) (contact_guard)] @constant.builtin

(final outcome: _ @constant.builtin)

(operator) @operator
["=" "->"] @operator
["(" ")" "{" "}"] @punctuation.bracket
"," @punctuation.delimiter

(comment) @comment
(string) @string
(number) @number
(unit (identifier) @type)
(unit) @type

(mission name: (string) @string.special)
(task name: (identifier) @function)
(final name: (identifier) @function)
(transition target: (identifier) @function)
(constraint name: (identifier) @variable)
(use constraint: (identifier) @variable)
(ignore constraint: (identifier) @variable)
(param name: (identifier) @constant)
(potential kind: (identifier) @function.builtin)
(comparison sensor: (identifier) @variable.builtin)
(control choice: (identifier) @constant.builtin)
(operational choice: (identifier) @constant.builtin)
(weight choice: (identifier) @constant.builtin)
