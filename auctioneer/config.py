"""How the market runs: objective, clearing rule, team bids and its timing (seconds)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, model_validator

from protocol.messages import Objective

Clearing = Literal["sequential", "combinatorial", "regret"]

MAX_WINDOW = 3600.0
"""Longest ``bid_window`` / ``ack_timeout`` (s) a market is configured with (a scenario's
``[market]`` table: wall seconds; scaled copies for a live run are not re-validated)."""


DEFAULT_FLOORS = 8
"""``floors`` of a market that does not set it, where floors apply: on the live 100-task burst
on 20 robots, k = 8 cut the time to the last award by a fifth at the same awards."""


class MarketConfig(BaseModel):
    """The market's settings, validated (frozen; unknown keys and mistyped values are refused).

    The one model of them: the auctioneer counts its times in market seconds; a scenario's
    ``[market]`` table is this model with its times in wall seconds of a live run, which
    ``launch_scripts.drive.build.market_config`` turns into the auctioneer's (scaled by the time
    scale live, the ``[sim]`` bid window and ack timeout in the simulator).

    - ``objective``: ``makespan`` (MiniMax: the latest finish) or ``total-time`` (MiniSum: the sum
      of the tasks' finish times).
    - ``clearing``: ``sequential`` (SSI: one award per round, or several with ``multi_award``),
      ``combinatorial`` (a set of awards per round, chosen exactly by a set-packing MILP) or
      ``regret`` (one award per round: the task whose best bid beats its second best by most).
    - ``team_bids``: whether pair bids are allowed (without them push tasks with
      ``solo_speed = 0`` and rendezvous tasks cannot be done and fail at once).
    - ``bid_window``: how long a call for bids stays open (0 suits the simulator, where messages
      take no market time and are delivered before a timer due at the same instant).
    - ``ack_timeout``: how long awarded robots have to acknowledge before the task goes back to
      auction.
    - ``join_timeout``: how long to wait for every expected robot's ``RobotState`` before the
      first round starts with whoever joined.
    - ``max_idle_rounds``: consecutive rounds in which a task gets no valid bid before it is
      reported failed.
    - ``max_award_attempts``: awards of one task that may fall through (refused, not acknowledged,
      reported failed) before it is reported failed; a robot's loss does not count.
    - ``standing_bids``: a bid stands until a robot of its team is sent an award, a cancellation
      or a release; later rounds ask only those robots to price (``CallForBids.repricing``).
      Without it every round asks every robot to price every open task.
    - ``multi_award``: sequential clearing awards, in one round, every bid SSI would pick next
      before it reaches a bid of a robot already awarded in the round
      (:func:`auctioneer.bid_book.standing_awards`).
    - ``pipeline_rounds``: a round that awarded tasks sends the next call for bids with its
      awards, not after their acks: the winners price again as soon as they hold their award
      (``Award.reprice_in``, ``CallForBids.after_awards``), so an SSI step costs one round trip
      to the winners, not two; the next round still clears only once every award of this one
      was acknowledged or withdrawn.  Same calls, bids and awards as without it, whenever no
      award is refused or withdrawn (a task taken back meanwhile waits one more round).
    - ``trading``: once no task is open, trade rounds move held, unstarted single-robot tasks
      between robots while that improves the team objective by more than ``trade_threshold``
      (s); ``improve_routes`` lets each robot re-order the unstarted, flexible part of its
      schedule first; ``max_trade_rounds`` bounds the trade rounds of one quiet spell; with at
      most ``swap_limit`` tradable tasks robots also quote swaps (two tasks exchanged), whose
      quotes grow with the square of the tasks; with ``swaps_after_stall``, above that limit, once
      a trade round finds no move the following trade rounds quote swaps too (until new tasks
      open): single moves first, while they are cheap and help, swaps from the local optimum they
      stop in.  ``swap_candidates`` (robots read it from the scenario): in a round with swaps, a
      robot quotes exchanges for at most that many tasks of other robots, the ones it would take
      on most cheaply (its insert quotes), so swap quotes grow with the tasks
      a robot holds, not with all of them.  ``trade_caps`` (on by default; it changes no move):
      under ``makespan`` each trade call says above which value no quote can be in a move, and
      robots bound those quotes instead of pricing them (:mod:`auctioneer.trade_caps`).
      ``chains`` (on by default; ``makespan`` only): a round with swaps in which no single move
      or swap improves makes the best ejection chain or cyclic exchange its quotes allow
      instead — a task from each robot to the next along a line of robots, all released first
      and then awarded, each changed schedule priced by its robot's own release, swap or insert
      quote (:mod:`auctioneer.chains`).
      With ``team_trading`` (off by default: every
      re-auction re-prices each held team task by every robot and pair, up to about 1.5 times
      the CPU of the rest of the market on team-heavy instances), held, unstarted team
      tasks (pushes, rendezvous) are re-auctioned once no single-task trade helps and every
      task has been released (``CallForBids.held_by``): the holders price as if they had
      released the task, every robot and pair bids, and the task moves (to another pair, a pair
      with one of its members, the same pair at a better place, or one robot) only when that
      improves the team objective by more than ``trade_threshold``; both holders release first,
      then the new team is awarded.  With ``joint_team_trades`` as well (off by default), once
      such a re-auction moves nothing, every two held team tasks whose teams share a robot are
      re-auctioned together (``CallForBids.held_jointly``): the holders price as if both were
      released, and both move at once, each to a team of its own, only when that improves the
      team objective by more than ``trade_threshold`` — the compound move no single re-auction
      makes (taking the shared robot off one task moves the other's meeting earlier).
    - ``recreate``: unset (``None``), on wherever trading is (``recreate_in_use``); ``false``
      turns it off; ``true`` asks for it, and without trading is refused.  Once no trade or
      re-auction helps and every task has been released, if at
      most ``recreate_limit`` tasks are held and unstarted, the market recreates all of them
      (:mod:`auctioneer.recreate`): step by step, through calls whose robots price on their
      schedules without those tasks and with the ones placed so far (``CallForBids.placed``),
      SSI places them again, once from each of the first step's ``recreate_width`` best bids;
      the best recreation is made (release, then the awards in order) only if it improves the
      team objective by more than ``trade_threshold``.  Compound moves — several tasks and
      meetings moving at once, none of which helps alone — come from this.  Its cost is one
      call per step priced, re-pricing only the robots of the last placement; a step reached
      again is not priced again, and a rollout whose placements already bound it above the best
      recreation found is dropped (:mod:`auctioneer.recreate`).  The limit keeps it to small
      markets: a step re-prices every task still to place with every partner.  Once every
      rollout is done, detours around the best recreation found: at each of its last
      ``recreate_detour_depth`` steps, the ``recreate_detours`` best other placements that step
      was priced with (another team for the task, or another task) start a rollout of their own
      (under the best one's order), the last step first; again around each better one found, so
      a push moved from one pair's chain to the other's, or two pairs re-formed, at the end of
      the plan is found for a few more steps.  ``recreate_detours = 0``: none.  Then
      exchanges (``recreate_exchanges``: how many around each plan; 0, none): the best
      recreation replayed with one exchange made and every other placement kept in its order —
      two tasks' teams swapped, two pairs re-formed, a task given to another team that bid for
      it, a task placed earlier or later (:mod:`auctioneer.exchanges`); of those that can still
      win, the latest first change first, and as many again around each better one found (an
      iterated local search); once none beats the plan, once the wide neighbourhood around it
      (member swaps, segment swaps, relocations); once those converge too, once per best plan, kicks
      (``recreate_kicks``: how many; 24 by default, 0 none): the best plan's tail from its middle step on
      relabelled (a permutation of the robots applied to every team of it: every pair
      re-formed, each chain handed to other robots), each replayed and the exchanges then going
      on from it, the shortest first, though it is worse than the best plan: a descent from a
      worse plan reaches local optima the best one's neighbourhood does not; any plan on the way
      that beats the best is the best (an iterated local search's kick).  A recreation searches at most
      ``auctioneer.recreate.MAX_STEPS`` steps (fewer once a robot sent it
      ``auctioneer.recreate.FRAMES_PER_ROBOT`` frames), and prices its best plan again if its bids are
      older than the robots remember (``protocol.messages.REMEMBERED_CALLS`` calls), so the bids
      it awards are still on record with the robots.
    - ``string_ruins``: once no trade, re-auction or recreation helps, how many string ruins
      (:mod:`auctioneer.string_ruins`) are tried on the plan (0: none): a task of the makespan
      robot and the block of another robot's route it displaces (up to
      ``auctioneer.string_ruins.MAX_BLOCK`` tasks), chosen from the last trade round's quotes,
      recreated as a recreation is (every other task kept) and made only if that improves the
      team objective by more than ``trade_threshold``; only under ``makespan``, and only where
      at most ``string_ruin_limit`` single-robot tasks are held and unstarted (each ruin is a
      recreation: several calls to every robot), and above it on a plan that leaves robots
      idle: a fifth of them (at least two) with values below ``string_ruin_idle`` (0.55) of the
      makespan (0: never above the limit).  In the benchmark's worlds at most one robot is left that
      idle and no ruin runs above the limit; behind walls with few doorways several robots are
      left nearly idle, and there the ruins find shorter plans.
    - ``line_shifts``: on such a plan (``string_ruin_idle``, at any size), once the string ruins
      found nothing, how many line shifts (:mod:`auctioneer.line_shifts`) are tried (0: none):
      blocks of work moved along a line of robots, each to the next, from the makespan robot to
      an idle one (the line from the standing insert quotes), a recreation seeded with that
      plan (no rollouts) whose exchanges go on from it, made only if the team objective
      improves by more than ``trade_threshold``.
    - ``pair_slots``: places a robot considers for a new team leg in its schedule, the end of
      its committed work included: 1 appends every team task after all committed work; more
      also try the earliest places between the flexible legs after its last anchor, which the
      team leg then delays (:mod:`agents.pair_insertion`).  Robots read it from the scenario.
    - ``team_first``: under ``makespan``, while a task a team may do (a push, a rendezvous, a
      gathering) has a bid, a round awards only such tasks
      (:func:`auctioneer.clearing.teams_first`): team tasks are placed before the single-robot
      work that would otherwise fill the schedules they must fit after; ``team_order`` says
      which of them first: ``ssi`` (the clearing rule's choice) or
      ``largest`` (the one whose best bid is the largest, Max-Min).  Not under ``total-time``,
      where SSI's cheapest-first order is the one that keeps the sum of finish times small, nor
      with ``combinatorial`` clearing, whose packing weighs every task of a round at once (held
      to team tasks, both did worse on held-out instances).
    - ``meetings_last``: under ``makespan`` with sequential or regret clearing, a task that is
      only a meeting (a gathering, a rendezvous: ``WireTask.MEETING_ONLY``) is awarded only
      when no other task has a bid (:func:`auctioneer.clearing.meetings_last`), so it is
      appended where its team ends up instead of pulling the team together before its work.
    - ``insert_before_meetings``: a robot may insert a new task (or a traded one) before a
      committed pair leg whose meeting it still makes: the meeting does not move, so neither
      the partner nor anything after the pair leg changes.  Robots read it from the scenario.
    - ``open_joining``: robots outside the expected roster may join (else they are refused).
    - ``patience``: wall seconds a robot keeps working on its committed tasks and waits for an
      auctioneer that vanished without closing the market (it crashed, and ``meetmarket run`` or
      an operator restarts it from its ledger) before it gives up and exits
      (``meetmarket agent --patience`` overrides it).
    - ``max_bids_per_task``: bids one robot may send per task of a round; the rest are refused
      (``too_many_bids``), bounding what one robot costs a round.  The default, 32, covers an
      honest leader of teams of up to eight: one bid alone, one per consenting partner (7), and
      for each consent a new best team of every size 3..8 it can now fill (1 + 2 + ... + 6 =
      21), 29 in all.
    - ``floors``: bidding with floors.  Unset (``None``), it is on at ``DEFAULT_FLOORS`` where it
      applies (``sequential`` clearing with ``standing_bids``) and off elsewhere; ``0`` turns it
      off; ``k > 0`` asks for it, and with another clearing or without standing bids is refused.
      A robot asked to price prices only its ``k``
      cheapest single-robot tasks by a lower bound (its last prices) and states one floor for
      all the rest; the auctioneer awards a bid only when no floor could beat it, and otherwise
      asks the robots whose floor stopped it to price more (``CallForBids.deepen``): the same
      awards as without floors (:mod:`auctioneer.floors`), for less pricing and sometimes one
      more round trip.  Calls with a team task in them go without floors.  ``floors_in_use``
      is the ``k`` the market's calls carry.
    - ``pair_floors``: pair floors (``CallForBids.pair_floors``).  Unset (``None``), on where they
      apply (``sequential`` clearing with ``standing_bids``); ``false`` turns them off; ``true``
      with another clearing or without standing bids is refused.  An inviter bounds each pair
      after its partner's consent instead of pricing it; the auctioneer awards a bid only when no
      pair floor could beat it, and otherwise asks those pairs' inviters to price them
      (``CallForBids.price_pairs``): the same awards as without pair floors
      (:mod:`auctioneer.pair_floors`), for fewer pair questions and sometimes one more round.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    objective: Objective = "makespan"
    clearing: Clearing = "sequential"
    team_bids: StrictBool = True
    bid_window: StrictFloat = Field(default=0.2, ge=0.0, le=MAX_WINDOW)
    ack_timeout: StrictFloat = Field(default=1.0, gt=0.0, le=MAX_WINDOW)
    join_timeout: StrictFloat = Field(default=5.0, gt=0.0)
    max_idle_rounds: StrictInt = Field(default=3, ge=1)
    max_award_attempts: StrictInt = Field(default=5, ge=1)
    standing_bids: StrictBool = True
    multi_award: StrictBool = True
    pipeline_rounds: StrictBool = True
    trading: StrictBool = True
    improve_routes: StrictBool = True
    trade_threshold: StrictFloat = Field(default=1e-3, ge=0.0)
    team_trading: StrictBool = False
    joint_team_trades: StrictBool = False
    recreate: StrictBool | None = None
    """``None``: on wherever trades run (``recreate_in_use``); recreations start only where at
    most ``recreate_limit`` tasks are held and unstarted, so only small markets pay for them."""
    recreate_limit: StrictInt = Field(default=8, ge=2)
    recreate_width: StrictInt = Field(default=8, ge=1)
    recreate_detours: StrictInt = Field(default=1, ge=0)
    recreate_detour_depth: StrictInt = Field(default=3, ge=1)
    recreate_exchanges: StrictInt = Field(default=256, ge=0)
    recreate_kicks: StrictInt = Field(default=24, ge=0)
    string_ruins: StrictInt = Field(default=8, ge=0)
    """String ruins tried per plan once nothing else helps (:mod:`auctioneer.string_ruins`); 0: none."""
    string_ruin_limit: StrictInt = Field(default=24, ge=2)
    """String ruins run on every plan where at most this many single-robot tasks are held and
    unstarted; above it, only as ``string_ruin_idle`` says."""
    string_ruin_idle: StrictFloat = Field(default=0.55, ge=0.0, le=1.0)
    """Above ``string_ruin_limit`` held tasks, string ruins run only on a plan in which a fifth of
    the robots (at least two) have values below this fraction of the makespan
    (:func:`auctioneer.string_ruins.leaves_idle`); 0: never."""
    line_shifts: StrictInt = Field(default=4, ge=0)
    """Line shifts tried per plan once the string ruins found nothing, on a plan that leaves
    robots idle as ``string_ruin_idle`` says, at any size (:mod:`auctioneer.line_shifts`); 0: none."""
    max_trade_rounds: StrictInt = Field(default=1000, ge=0)
    swap_limit: StrictInt = Field(default=40, ge=0)
    swaps_after_stall: StrictBool = True
    swap_candidates: StrictInt = Field(default=20, ge=1)
    trade_caps: StrictBool = True
    chains: StrictBool = True
    open_joining: StrictBool = False
    """Robots outside the roster may join (refused ``not_in_roster`` otherwise)."""
    max_bids_per_task: StrictInt = Field(default=32, ge=1)
    patience: StrictFloat = Field(default=30.0, gt=0.0, le=24 * 3600.0)
    team_first: StrictBool = True
    team_order: Literal["ssi", "largest"] = "ssi"
    insert_before_meetings: StrictBool = True
    meetings_last: StrictBool = True
    floors: StrictInt | None = Field(default=None, ge=0, le=1 << 20)
    """``None``: ``DEFAULT_FLOORS`` where floors apply, else off (see ``floors_in_use``)."""
    pair_floors: StrictBool | None = None
    """``None``: on where pair floors apply, else off (see ``pair_floors_in_use``)."""
    pair_slots: StrictInt = Field(default=4, ge=1, le=9)
    """At most ``MAX_TEAM_SLOTS + 1`` (a partner offers its earlier places in a ``TeamReply``)."""

    @property
    def floors_in_use(self) -> int:
        """The ``k`` of ``CallForBids.floors`` (0: off): ``floors`` when set, else
        ``DEFAULT_FLOORS`` with sequential clearing and standing bids (the floor cut needs both)."""
        if self.floors is not None:
            return self.floors
        return DEFAULT_FLOORS if self.clearing == "sequential" and self.standing_bids else 0

    @property
    def pair_floors_in_use(self) -> bool:
        """Whether ordinary calls carry ``CallForBids.pair_floors``: ``pair_floors`` when set,
        else with sequential clearing and standing bids (the cut walks a book of standing bids)."""
        if self.pair_floors is not None:
            return self.pair_floors
        return self.clearing == "sequential" and self.standing_bids

    @property
    def recreate_in_use(self) -> bool:
        """Whether the market recreates held tasks: ``recreate`` when set, else on with trading
        (recreations run once trades stop)."""
        return self.trading if self.recreate is None else self.recreate

    @model_validator(mode="after")
    def _floors_need_standing_sequential(self) -> MarketConfig:
        if self.floors and not self.standing_bids:
            raise ValueError(
                f"floors = {self.floors} needs standing_bids = true (floors cut a book of standing bids)"
            )
        if self.floors and self.clearing != "sequential":
            raise ValueError(f"floors = {self.floors} needs clearing = 'sequential', not {self.clearing!r}")
        if self.pair_floors and not (self.standing_bids and self.clearing == "sequential"):
            raise ValueError(
                "pair_floors = true needs standing_bids = true and clearing = 'sequential' "
                f"(they cut a book of standing bids), not clearing = {self.clearing!r}"
            )
        if self.joint_team_trades and not self.team_trading:
            # joint re-auctions run inside team re-auctions: without them the switch would do nothing
            raise ValueError("joint_team_trades = true needs team_trading = true")
        if self.recreate and not self.trading:
            # recreations start once no trade helps: without trade rounds there is no such moment
            raise ValueError("recreate = true needs trading = true")
        return self
