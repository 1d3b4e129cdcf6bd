/**
 * @file The wmm mission language (docs/language.md, "Grammar (EBNF)"): one mission of
 *       tasks, transitions on sensor events, constraints with hysteresis and blends.
 * @license MIT
 */

/// <reference types="tree-sitter-cli/dsl" />
// @ts-check

const commaSep1 = (rule) => seq(rule, repeat(seq(',', rule)));

module.exports = grammar({
  name: 'wmm',

  extras: ($) => [/\s/, $.comment],

  // Keywords are words: `limits`, `normal`, `default`, ... stay names wherever the keyword
  // is not expected, as the parser of wmm-lang reads them.
  word: ($) => $.identifier,

  rules: {
    // A file is one mission: an empty file (or one of comments) is an error, as in wmm.
    source_file: ($) => $.mission,

    mission: ($) =>
      seq('mission', field('name', $.string), '{', repeat($._item), '}'),

    _item: ($) =>
      choice(
        $.robot,
        $.scene,
        $.period,
        $.actuator_period,
        $.control,
        $.operational,
        $.weight,
        $.blend,
        $.slow_down,
        $.alpha_max,
        $.takeover,
        $.contact,
        $.constraint,
        $.param,
        $.task,
        $.final,
      ),

    robot: ($) => seq('robot', field('path', $.string)),
    scene: ($) => seq('scene', field('path', $.string)),
    period: ($) => seq('period', $._quantity),
    actuator_period: ($) => seq('actuator', 'period', $._quantity),
    control: ($) => seq('control', field('choice', $.identifier)),
    operational: ($) => seq('operational', field('choice', $.identifier)),
    weight: ($) => seq('weight', field('choice', $.identifier)),
    blend: ($) => seq('blend', $._quantity),
    slow_down: ($) => seq('slow_down', 'when', $.comparison),
    alpha_max: ($) => seq('alpha_max', choice($._quantity, 'armijo')),
    // Each of `margin` and `dwell` at most once, in either order.
    takeover: ($) =>
      seq(
        'takeover',
        choice(
          seq($._margin, optional($._dwell)),
          seq($._dwell, optional($._margin)),
        ),
      ),
    _margin: ($) => seq('margin', field('margin', $._quantity)),
    _dwell: ($) => seq('dwell', field('dwell', $._quantity)),
    contact: ($) => seq('contact', 'at', $._quantity),
    param: ($) =>
      seq('param', field('name', $.identifier), '=', field('default', $._quantity)),

    constraint: ($) =>
      seq(
        'constraint',
        field('name', $.identifier),
        '=',
        $.potential,
        optional('default'),
        optional('always'),
        optional($.constraint_block),
      ),
    constraint_block: ($) => seq('{', repeat($._constraint_statement), '}'),
    potential: ($) =>
      seq(
        field('kind', $.identifier),
        optional(seq('(', commaSep1(choice($.direction, $.identifier)), ')')),
      ),
    direction: ($) =>
      seq('normal', '(', choice(field('surface', $.identifier), commaSep1($.quantity)), ')'),
    _constraint_statement: ($) =>
      choice($.gain, $.activate, $.release, $.blend, $.takeover, $.filter_gain),
    gain: ($) => seq('gain', $._quantity),
    activate: ($) => seq('activate', 'when', $.comparison),
    release: ($) => seq('release', 'when', $.comparison),
    filter_gain: ($) => seq('filter_gain', $._quantity),

    task: ($) => seq('task', field('name', $.identifier), $.task_body),
    task_body: ($) => seq('{', repeat($._statement), '}'),
    _statement: ($) =>
      choice($.move, $.hold, $.push, $.teleop, $.use, $.ignore, $.carry, $.transition),
    move: ($) =>
      seq(
        'move',
        choice(
          seq('to', $.point, optional(seq('via', commaSep1($.point)))),
          seq('along', 'tangent', '(', field('surface', $.identifier), ')', 'by', $._quantity),
        ),
        $.trapezoid,
      ),
    point: ($) => seq('(', commaSep1($._quantity), ')'),
    trapezoid: ($) => seq('trapezoid', $.bounds),
    bounds: ($) =>
      seq(
        '(',
        'vmax',
        $._quantity,
        ',',
        'amax',
        $._quantity,
        optional(seq(',', 'wmax', $._quantity, ',', 'wamax', $._quantity)),
        ')',
      ),
    hold: (_) => 'hold',
    push: ($) =>
      seq(
        'push',
        $._quantity,
        'along',
        'normal',
        '(',
        field('surface', $.identifier),
        ')',
        optional($.gains),
      ),
    gains: ($) => seq('gains', '(', 'kp', $._quantity, ',', 'ki', $._quantity, ')'),
    teleop: ($) => seq('teleop', field('input', $.string), 'limits', $.bounds),
    use: ($) =>
      seq(
        'use',
        field('constraint', $.identifier),
        optional(
          seq(
            'within',
            $._quantity,
            'of',
            field('surface', $.identifier),
            optional(seq('release', $._quantity)),
          ),
        ),
      ),
    ignore: ($) => seq('ignore', field('constraint', $.identifier)),
    carry: ($) => seq('carry', choice('none', seq($._quantity, optional(seq('at', $.point))))),
    transition: ($) =>
      seq(
        'on',
        field('guard', $._guard),
        optional(seq('for', field('hold', $._quantity))),
        '->',
        field('target', $.identifier),
      ),

    _guard: ($) =>
      choice(
        $.or,
        $.and,
        $.not,
        $.parenthesized,
        $.done,
        $.contact_guard,
        $.signal,
        $.comparison,
      ),
    or: ($) => prec.left(1, seq($._guard, 'or', $._guard)),
    and: ($) => prec.left(2, seq($._guard, 'and', $._guard)),
    not: ($) => prec(3, seq('not', $._guard)),
    parenthesized: ($) => seq('(', $._guard, ')'),
    done: (_) => 'done',
    contact_guard: (_) => 'contact',
    signal: ($) => seq('signal', $.comparison),
    comparison: ($) =>
      seq(field('sensor', $.identifier), field('operator', $.operator), field('value', $._quantity)),
    operator: (_) => choice('<', '<=', '>', '>='),

    final: ($) =>
      seq('final', field('name', $.identifier), optional(field('outcome', choice('success', 'failure')))),

    _quantity: ($) => choice($.quantity, $.identifier),
    quantity: ($) => seq($.number, optional($.unit)),
    // `m`, `ms`, `m/s2`, `m/s^2`, `m/s²`, `deg/s`, `N·m`, `N*m`: written against the number's
    // unit letters, with no space inside.
    unit: ($) =>
      seq(
        $.identifier,
        repeat(seq(token.immediate(choice('/', '^', '·', '*')), token.immediate(/[A-Za-z0-9²]+/))),
        optional(token.immediate('²')),
      ),
    number: (_) => /[+-]?[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?/,
    identifier: (_) => /[A-Za-z_][A-Za-z0-9_]*/,
    string: (_) => /"[^"\n]*"/,
    comment: (_) => token(seq('//', /[^\n]*/)),
  },
});
