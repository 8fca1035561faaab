"""Drawing worlds and trajectories to PNG for run reports (matplotlib, Agg; no pyplot state)."""
import math

from matplotlib import patches
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
import numpy as np

from sim_node.worldfile import Circle, is_moving, load_world, reference_point, WorldSpec

OBSTACLE_STYLE = dict(facecolor='0.45', edgecolor='0.15', linewidth=1.0, zorder=2)
# Doors open or close between episodes: drawn hatched, whatever their state.
DOOR_STYLE = dict(facecolor='none', edgecolor='tab:brown', hatch='///', linewidth=1.0, zorder=2)
# Moving obstacles: drawn at their start pose (where every episode starts them), lighter, with
# the path of their reference point dashed.
MOVING_STYLE = dict(facecolor='0.75', edgecolor='tab:purple', linewidth=1.0, zorder=2)
PATH_STYLE = dict(color='tab:purple', linestyle='--', linewidth=1.0, zorder=3)
AWARD_COLOURS = {1: 'gold', -1: 'orangered'}  # paper: cluster-creation points in yellow


def robot_colours(spec):
    """{robot name: colour} of a world of several robots (tab10, then tab20, in file order);
    {} for a one-robot world, drawn in the one-robot colours."""
    if not isinstance(spec, WorldSpec):
        spec = load_world(spec)
    names = spec.robot_names
    if len(names) < 2:
        return {}
    from matplotlib import colormaps
    cmap = colormaps['tab10' if len(names) <= 10 else 'tab20']
    return {name: cmap(i % cmap.N) for i, name in enumerate(names)}


def _draw_start_goal(ax, robot, start_colour, goal_colour):
    sx, sy, syaw = robot.start
    jx, jy, _ = robot.start_jitter
    if jx > 0 or jy > 0:
        ax.add_patch(patches.Rectangle((sx - jx, sy - jy), 2 * jx, 2 * jy, fill=False,
                                       edgecolor=start_colour, linestyle=':', linewidth=1.0,
                                       zorder=1))
    ax.add_patch(patches.Circle((sx, sy), robot.radius, facecolor='none',
                                edgecolor=start_colour, linewidth=1.5, zorder=4))
    ax.plot([sx, sx + 2.5 * robot.radius * math.cos(syaw)],
            [sy, sy + 2.5 * robot.radius * math.sin(syaw)], color=start_colour, zorder=4)
    gx, gy = robot.goal
    ax.add_patch(patches.Circle((gx, gy), robot.goal_radius, facecolor=goal_colour, alpha=0.35,
                                edgecolor=goal_colour, zorder=1))
    ax.plot([gx], [gy], marker='*', color=goal_colour, markersize=12, zorder=4)


def draw_world(ax, spec):
    """Draw the walls, obstacles (moving ones at their start pose, their path dashed), doors,
    start region and goal of `spec` on a matplotlib Axes; in a world of several robots, each
    robot's start region and goal in its colour (robot_colours)."""
    if not isinstance(spec, WorldSpec):
        spec = load_world(spec)
    w, h = spec.size
    ax.add_patch(patches.Rectangle((0, 0), w, h, fill=False, edgecolor='black', linewidth=2.0,
                                   zorder=3))
    for obs in spec.obstacles:
        style = MOVING_STYLE if is_moving(obs) else OBSTACLE_STYLE
        if isinstance(obs, Circle):
            ax.add_patch(patches.Circle(obs.center, obs.radius, **style))
        else:
            ax.add_patch(patches.Polygon(obs.vertices(), closed=True, **style))
        if is_moving(obs):
            path = [reference_point(obs)] + list(obs.motion.waypoints)
            if obs.motion.loop:
                path.append(path[0])
            ax.plot([p[0] for p in path], [p[1] for p in path], **PATH_STYLE)
    for door in spec.doors:
        ax.add_patch(patches.Polygon(door.vertices(), closed=True, **DOOR_STYLE))
    colours = robot_colours(spec)
    for robot in spec.robots:
        colour = colours.get(robot.name)
        _draw_start_goal(ax, robot, colour or 'tab:blue', colour or 'tab:green')
    ax.set_xlim(-0.02 * w, 1.02 * w)
    ax.set_ylim(-0.02 * h, 1.02 * h)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')


def plot_trajectories(spec, trajectories, path, markers=None, title=None, dpi=100,
                      robots=None):
    """Write a PNG of the world with one line per trajectory (N x 2 or N x 3 arrays of x, y[,
    yaw]) and optional cluster-creation markers [(x, y, award)], award +1 or -1. Returns path.

    A world of several robots: ``robots`` names the robot of each trajectory (one name per
    trajectory, names of ``spec.robots``); each robot's start region, goal and trajectories
    are drawn in its colour, with a legend by robot name. Without ``robots`` the trajectories
    are coloured by their order, as in a one-robot world."""
    if not isinstance(spec, WorldSpec):
        spec = load_world(spec)
    fig = Figure(figsize=(7, 7))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_world(ax, spec)
    by_robot = robot_colours(spec)
    trajectories = list(trajectories or [])
    if robots is not None:
        robots = list(robots)
        if len(robots) != len(trajectories):
            raise ValueError('robots: one name per trajectory (%d), got %d'
                             % (len(trajectories), len(robots)))
        unknown = sorted(set(robots) - set(by_robot))
        if unknown:
            raise ValueError('robots: %s not among the robots of world %s (%s)'
                             % (', '.join(map(repr, unknown)), spec.name,
                                ', '.join(spec.robot_names)))
        colours = [by_robot[name] for name in robots]
    else:
        colours = _colours(len(trajectories))
    if by_robot:
        handles = [Line2D([], [], color='0.3', marker='o', fillstyle='none', linestyle='',
                          label='start'),
                   Line2D([], [], color='0.3', marker='*', linestyle='', markersize=10,
                          label='goal')]
    else:
        handles = [Line2D([], [], color='tab:blue', marker='o', fillstyle='none',
                          linestyle='', label='start'),
                   Line2D([], [], color='tab:green', marker='*', linestyle='', markersize=10,
                          label='goal')]
    for i, traj in enumerate(trajectories):
        xy = np.asarray(traj, dtype=float)
        if xy.ndim != 2 or xy.shape[0] == 0 or xy.shape[1] not in (2, 3):
            raise ValueError('trajectory %d must be an N x 2 or N x 3 array, got shape %s'
                             % (i, xy.shape))
        ax.plot(xy[:, 0], xy[:, 1], color=colours[i], linewidth=1.2, zorder=5)
        ax.plot(xy[0, 0], xy[0, 1], marker='o', color=colours[i], markersize=4, zorder=6)
        ax.plot(xy[-1, 0], xy[-1, 1], marker='x', color=colours[i], markersize=6, zorder=6)
    if robots is not None:
        for name in spec.robot_names:
            count = robots.count(name)
            handles.append(Line2D([], [], color=by_robot[name], label='%s (%d trajector%s)'
                                  % (name, count, 'y' if count == 1 else 'ies')))
    elif by_robot:
        for name in spec.robot_names:
            handles.append(Line2D([], [], color=by_robot[name], linewidth=4, alpha=0.6,
                                  label=name))
    if trajectories and robots is None:
        handles.append(Line2D([], [], color=colours[0], label='trajectory (%d)'
                              % len(trajectories)))
    if markers:
        m = np.asarray(markers, dtype=float).reshape(-1, 3)
        for award, label in ((1, 'new cluster, award +1'), (-1, 'new cluster, award -1')):
            sel = np.sign(m[:, 2]) == award
            if sel.any():
                ax.scatter(m[sel, 0], m[sel, 1], s=70, color=AWARD_COLOURS[award],
                           edgecolors='black', linewidths=0.8, zorder=7)
                handles.append(Line2D([], [], marker='o', linestyle='', markersize=8,
                                      markerfacecolor=AWARD_COLOURS[award],
                                      markeredgecolor='black', label=label))
    ax.legend(handles=handles, loc='upper left', fontsize=8, framealpha=0.85)
    ax.set_title(title if title is not None else spec.name)
    fig.savefig(path, dpi=dpi, bbox_inches='tight')
    return path


def _colours(n):
    if n <= 0:
        return []
    from matplotlib import colormaps
    cmap = colormaps['viridis']
    return [cmap(0.1 + 0.75 * i / max(1, n - 1)) for i in range(n)]
